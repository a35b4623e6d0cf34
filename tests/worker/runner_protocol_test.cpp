// The worker <-> job runner framing: frames cut from a stream however it arrives, the size cap,
// and the request read back from a file descriptor with its version checked.
#include <gtest/gtest.h>
#include <unistd.h>

#include <string>

#include "scanrig/v1/job_runner.pb.h"
#include "worker/runner/runner_protocol.h"

namespace scanrig::worker {
namespace {

v1::RunnerEvent progress(const std::string& stage, double fraction) {
  v1::RunnerEvent e;
  e.mutable_progress()->set_stage(stage);
  e.mutable_progress()->set_fraction(fraction);
  return e;
}

TEST(RunnerProtocol, FramesSurviveAnySplitOfTheStream) {
  v1::RunnerEvent outcome;
  outcome.mutable_outcome()->set_code("OK");
  outcome.mutable_outcome()->add_levels()->set_name("L0");
  const std::string stream = encode_frame(progress("fit", 0.25)) +
                             encode_frame(progress("map", 0.5)) + encode_frame(outcome);
  for (size_t piece = 1; piece <= stream.size(); piece += 3) {
    FrameReader reader;
    std::vector<v1::RunnerEvent> events;
    for (size_t at = 0; at < stream.size(); at += piece) {
      reader.append(std::string_view(stream).substr(at, piece));
      std::string frame;
      while (reader.next(&frame)) {
        events.emplace_back();
        ASSERT_TRUE(events.back().ParseFromString(frame));
      }
    }
    ASSERT_EQ(events.size(), 3u) << "pieces of " << piece << " bytes";
    EXPECT_EQ(events[1].progress().stage(), "map");
    EXPECT_EQ(events[2].outcome().levels(0).name(), "L0");
    EXPECT_EQ(reader.pending_bytes(), 0u);
    EXPECT_TRUE(reader.status().ok());
  }
}

TEST(RunnerProtocol, OversizedLengthBreaksTheStream) {
  FrameReader reader;
  reader.append(std::string("\x7f\xff\xff\xff", 4) + "x");
  std::string frame;
  EXPECT_FALSE(reader.next(&frame));
  EXPECT_EQ(reader.status().code(), absl::StatusCode::kDataLoss) << reader.status();
  reader.append(encode_frame(progress("fit", 1)));
  EXPECT_FALSE(reader.next(&frame)) << "nothing follows a broken frame";
}

TEST(RunnerProtocol, RequestIsReadWithItsVersionChecked) {
  auto read_back = [](const v1::RunnerRequest& request) {
    int fds[2];
    EXPECT_EQ(pipe(fds), 0);
    EXPECT_TRUE(write_frame(fds[1], request).ok());
    close(fds[1]);
    auto got = read_request(fds[0]);
    close(fds[0]);
    return got;
  };
  v1::RunnerRequest request;
  request.set_protocol_version(kRunnerProtocolVersion);
  request.set_scan_path("dir/scan.drc");
  request.set_last_stage("fit");
  const auto good = read_back(request);
  ASSERT_TRUE(good.ok()) << good.status();
  EXPECT_EQ(good->scan_path(), "dir/scan.drc");
  EXPECT_EQ(good->last_stage(), "fit");

  request.set_protocol_version(kRunnerProtocolVersion + 1);
  EXPECT_EQ(read_back(request).status().code(), absl::StatusCode::kFailedPrecondition)
      << "another version is refused";

  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  ASSERT_EQ(write(fds[1], "\0\0", 2), 2);
  close(fds[1]);
  EXPECT_EQ(read_request(fds[0]).status().code(), absl::StatusCode::kInvalidArgument)
      << "a cut-off frame is refused";
  close(fds[0]);
}

}  // namespace
}  // namespace scanrig::worker
