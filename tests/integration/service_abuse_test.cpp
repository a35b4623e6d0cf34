// The front end against hostile clients, with real processes on 127.0.0.1: one tenant's
// hundred uploads trickling a byte a second, garbage and truncated HTTP/2 on both ports, and
// an upload that declares 2 GiB and sends 10 bytes.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <random>
#include <string>
#include <thread>

#include <grpcpp/grpcpp.h>

#include "integration/service_cluster.h"
#include "proto/contract/sha256.h"

namespace scanrig::testing {
namespace {

namespace v1 = scanrig::v1;
using std::chrono::milliseconds;
using std::chrono::steady_clock;

double seconds_since(steady_clock::time_point t0) {
  return std::chrono::duration<double>(steady_clock::now() - t0).count();
}

// Another tenant's whole submit (the CLI: connect, upload, answer), in seconds.
double timed_submit(Cluster& c, const Subject& subject) {
  const auto t0 = steady_clock::now();
  const CliResult r =
      c.cli({"submit", subject.scan, "--landmarks", subject.landmarks}, c.other_tenant_token());
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return seconds_since(t0);
}

struct SlowUpload {
  grpc::ClientContext ctx;
  v1::SubmitJobResponse response;
  std::unique_ptr<grpc::ClientWriter<v1::SubmitJobRequest>> writer;
  bool open = true;  ///< Write() has not failed yet
};

// 100 SubmitJob streams of tenant A, each sending one byte a second after its header, while
// tenant B submits: B's submit takes at most a second longer than on an idle front end. A's
// streams past its upload cap are refused at their header.
TEST(ServiceAbuse, HundredTricklingUploadsOfOneTenantDelayNoOtherTenant) {
  const Subject& subject = small_subject();
  Cluster c;
  c.start_server();
  const std::string scan = slurp(subject.scan);
  const std::string landmarks = slurp(subject.landmarks);
  double idle_s = timed_submit(c, subject);
  idle_s = std::min(idle_s, timed_submit(c, subject));

  constexpr int kStreams = 100, kChannels = 5;
  std::vector<std::unique_ptr<v1::JobService::Stub>> stubs;
  for (int i = 0; i < kChannels; ++i) {
    grpc::ChannelArguments args;
    args.SetInt("scanrig.channel", i);  // a connection of its own
    stubs.push_back(v1::JobService::NewStub(
        grpc::CreateCustomChannel(c.address(), grpc::InsecureChannelCredentials(), args)));
  }
  std::vector<std::unique_ptr<SlowUpload>> uploads;
  for (int i = 0; i < kStreams; ++i) {
    auto u = std::make_unique<SlowUpload>();
    u->ctx.AddMetadata("authorization", "Bearer " + c.client_token());
    u->ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
    u->writer = stubs[i % kChannels]->SubmitJob(&u->ctx, &u->response);
    v1::SubmitJobRequest msg;
    auto* h = msg.mutable_header();
    h->set_landmarks_json(landmarks);
    h->set_scan_size(static_cast<int64_t>(scan.size()));
    h->set_scan_sha256(service::sha256_of(scan).value());
    u->writer->Write(msg);
    uploads.push_back(std::move(u));
  }
  std::atomic<bool> stop{false};
  std::thread trickle([&] {
    for (size_t sent = 0; !stop.load(); ++sent) {
      v1::SubmitJobRequest msg;
      msg.set_chunk(scan.substr(sent % scan.size(), 1));
      for (auto& u : uploads) {
        if (u->open) u->open = u->writer->Write(msg);
      }
      for (int i = 0; i < 10 && !stop.load(); ++i) std::this_thread::sleep_for(milliseconds(100));
    }
  });
  std::this_thread::sleep_for(milliseconds(2500));
  double worst_s = 0;
  for (int i = 0; i < 3; ++i) worst_s = std::max(worst_s, timed_submit(c, subject));
  stop = true;
  trickle.join();
  int refused = 0, trickling = 0;
  for (auto& u : uploads) {
    // A trickling upload ends short of its declared size; a refused one was refused already.
    u->writer->WritesDone();
    const grpc::Status st = u->writer->Finish();
    refused += st.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED ? 1 : 0;
    trickling += st.error_code() == grpc::StatusCode::INVALID_ARGUMENT &&
                         st.error_message().find("were declared") != std::string::npos
                     ? 1
                     : 0;
  }
  EXPECT_EQ(trickling, 4) << "the tenant's cap of concurrent uploads was open to it";
  EXPECT_EQ(refused, kStreams - 4) << "the rest were refused at their header";
  EXPECT_LT(worst_s, idle_s + 1.0) << "tenant B's submit: " << idle_s << " s idle, " << worst_s
                                   << " s beside 100 trickling uploads";
  std::printf(
      "tenant B submit: %.3f s on an idle front end, at worst %.3f s beside 100 "
      "trickling uploads of tenant A\n",
      idle_s, worst_s);
  EXPECT_EQ(c.temp_blob_count(), 0) << "the cut uploads left nothing";
}

// Sends `bytes` on a fresh TCP connection to `address` (host:port) and closes it, or leaves it
// open when `keep` is given.
void send_raw(const std::string& address, const std::string& bytes, int* keep = nullptr) {
  const size_t colon = address.rfind(':');
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(std::stoi(address.substr(colon + 1))));
  inet_pton(AF_INET, address.substr(0, colon).c_str(), &addr.sin_addr);
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0) << address;
  (void)!write(fd, bytes.data(), bytes.size());
  if (keep != nullptr) {
    *keep = fd;
  } else {
    close(fd);
  }
}

// Random bytes, a truncated connection preface, a frame that announces 16 MB and stops, and
// connections left open half-way, on the client and the worker port: the front end serves on.
TEST(ServiceAbuse, GarbageAndTruncatedHttp2OnBothPortsLeaveTheFrontEndServing) {
  const Subject& subject = small_subject();
  ClusterOptions o;
  o.pipeline_until = "decode";
  Cluster c(o);
  c.start_server();
  const std::string preface = "PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n";
  std::mt19937 rng(11);
  std::string noise(64 << 10, '\0');
  for (char& ch : noise) ch = static_cast<char>(rng());
  // A frame header: 24-bit length 0xFFFFFF, type DATA, stream 1; nothing after it.
  const std::string huge_frame("\xff\xff\xff\x00\x00\x00\x00\x00\x01", 9);
  // SETTINGS of length 6 with only 3 bytes of payload.
  const std::string cut_settings("\x00\x00\x06\x04\x00\x00\x00\x00\x00\x00\x03\x00", 12);
  std::vector<int> held;
  for (const std::string& address : {c.address(), c.worker_address()}) {
    for (int i = 0; i < 20; ++i) send_raw(address, noise.substr(0, (i + 1) * 3000));
    send_raw(address, preface.substr(0, 10));
    send_raw(address, preface + huge_frame);
    send_raw(address, preface + cut_settings);
    for (int i = 0; i < 20; ++i) {
      int fd = -1;
      send_raw(address, preface + cut_settings, &fd);
      held.push_back(fd);
    }
  }
  EXPECT_TRUE(Cluster::process_alive(c.server_pid()));
  const CliResult r = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks});
  EXPECT_EQ(r.exit_code, 0) << "a well-formed client is served beside the garbage: " << r.err;
  c.start_worker(0);
  const auto done = c.wait_terminal({r.out.substr(0, r.out.find('\n'))}, 120);
  ASSERT_EQ(done.size(), 1u);
  EXPECT_EQ(done[0].state(), v1::JOB_STATE_SUCCEEDED) << "and a worker beside it";
  for (int fd : held) close(fd);
}

// A header declaring a 2 GiB scan, then 10 bytes: refused at the header, nothing stored.
TEST(ServiceAbuse, TwoGibibyteDeclaredScanIsRefusedUpFront) {
  const Subject& subject = small_subject();
  Cluster c;
  c.start_server();
  auto stub = c.job_stub();
  grpc::ClientContext ctx;
  prepare_call(ctx, c.client_token());
  v1::SubmitJobResponse response;
  const auto t0 = steady_clock::now();
  auto writer = stub->SubmitJob(&ctx, &response);
  v1::SubmitJobRequest msg;
  auto* h = msg.mutable_header();
  h->set_landmarks_json(slurp(subject.landmarks));
  h->set_scan_size(2ll << 30);
  h->set_scan_sha256(std::string(64, 'a'));
  writer->Write(msg);
  msg.Clear();
  msg.set_chunk("0123456789");
  writer->Write(msg);
  writer->WritesDone();
  const grpc::Status st = writer->Finish();
  EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << st.error_message();
  EXPECT_NE(st.error_message().find("max_scan_bytes"), std::string::npos) << st.error_message();
  EXPECT_LT(seconds_since(t0), 2.0) << "refused at once, not after a wait";
  EXPECT_EQ(c.blob_count(), 0);
  EXPECT_EQ(c.temp_blob_count(), 0);
}

}  // namespace
}  // namespace scanrig::testing
