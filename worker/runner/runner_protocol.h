#pragma once
// The worker <-> job runner protocol's framing (docs/job_protocol.md): every message is a
// 4-byte big-endian length followed by that many bytes of a serialized protobuf message
// (proto/scanrig/v1/job_runner.proto). The worker writes one RunnerRequest frame to the file
// that becomes the runner's stdin; the runner writes RunnerEvent frames (a hello, progress,
// one outcome) to fd 3.
//
//   // runner
//   SCANRIG_ASSIGN_OR_RETURN(v1::RunnerRequest request, read_request(STDIN_FILENO));
//   write_frame(kRunnerEventFd, event);
//
//   // worker
//   FrameReader reader;
//   reader.append(child.read_available());
//   std::string frame;
//   while (reader.next(&frame)) { v1::RunnerEvent event; event.ParseFromString(frame); ... }
//   if (!reader.status().ok()) stop_the_runner(reader.status());
#include <cstdint>
#include <string>
#include <string_view>

#include "core/status.h"

namespace google::protobuf {
class MessageLite;
}
namespace scanrig::v1 {
class RunnerRequest;
}

namespace scanrig::worker {

/// Bumped on any change a runner of the previous version would misread.
inline constexpr uint32_t kRunnerProtocolVersion = 1;
/// The runner's event pipe, as its file descriptor number in the runner.
inline constexpr int kRunnerEventFd = 3;
/// No frame is larger (the level table is a few KiB; the request carries the job's landmarks
/// and settings, both capped far below this at submit).
inline constexpr uint32_t kMaxFrameBytes = 16u << 20;

/// `message` as one frame: length prefix and bytes.
std::string encode_frame(const google::protobuf::MessageLite& message);

/// Writes `message` as one frame to `fd` with one write(2) call where the pipe takes it whole
/// (retrying short writes), so frames written under a lock never interleave.
Status write_frame(int fd, const google::protobuf::MessageLite& message);

/// Reads the one RunnerRequest frame from `fd` (blocking) and checks its protocol version.
StatusOr<v1::RunnerRequest> read_request(int fd);

/// Cuts a byte stream into frames as the bytes arrive, in any pieces.
class FrameReader {
 public:
  /// Adds bytes read from the stream.
  void append(std::string_view bytes);
  /// The next whole frame's bytes into `frame`; false when none is complete yet or the stream
  /// broke the framing (then status() says how, and no frame follows).
  bool next(std::string* frame);
  /// Not OK once a length prefix was over kMaxFrameBytes.
  const Status& status() const { return status_; }
  /// Bytes received that are not yet part of a whole frame.
  size_t pending_bytes() const { return buffer_.size() - start_; }

 private:
  std::string buffer_;
  size_t start_ = 0;
  Status status_;
};

}  // namespace scanrig::worker
