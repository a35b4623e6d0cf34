#include "worker/runner/runner_protocol.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "scanrig/v1/job_runner.pb.h"

namespace scanrig::worker {
namespace {

constexpr size_t kPrefixBytes = 4;

uint32_t decode_length(const char* p) {
  const auto* u = reinterpret_cast<const unsigned char*>(p);
  return (uint32_t{u[0]} << 24) | (uint32_t{u[1]} << 16) | (uint32_t{u[2]} << 8) | uint32_t{u[3]};
}

Status write_all(int fd, std::string_view bytes) {
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd, bytes.data(), bytes.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return absl::UnavailableError(std::string("write: ") + std::strerror(errno));
    bytes.remove_prefix(static_cast<size_t>(n));
  }
  return absl::OkStatus();
}

}  // namespace

std::string encode_frame(const google::protobuf::MessageLite& message) {
  const std::string body = message.SerializeAsString();
  const auto n = static_cast<uint32_t>(body.size());
  std::string frame = {static_cast<char>(n >> 24), static_cast<char>(n >> 16),
                       static_cast<char>(n >> 8), static_cast<char>(n)};
  return frame + body;
}

Status write_frame(int fd, const google::protobuf::MessageLite& message) {
  return write_all(fd, encode_frame(message));
}

StatusOr<v1::RunnerRequest> read_request(int fd) {
  std::string bytes;
  char buffer[1 << 16];
  while (true) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return absl::InvalidArgumentError(std::string("read: ") + std::strerror(errno));
    if (n == 0) break;
    bytes.append(buffer, static_cast<size_t>(n));
    if (bytes.size() > kMaxFrameBytes + kPrefixBytes) break;
  }
  FrameReader reader;
  reader.append(bytes);
  std::string frame;
  if (!reader.next(&frame)) {
    return reader.status().ok()
               ? absl::InvalidArgumentError("the request is not one whole frame (" +
                                            std::to_string(bytes.size()) + " bytes)")
               : reader.status();
  }
  v1::RunnerRequest request;
  if (!request.ParseFromString(frame)) {
    return absl::InvalidArgumentError("the request frame is not a RunnerRequest");
  }
  if (request.protocol_version() != kRunnerProtocolVersion) {
    return absl::FailedPreconditionError(
        "the worker speaks runner protocol version " + std::to_string(request.protocol_version()) +
        ", this runner version " + std::to_string(kRunnerProtocolVersion));
  }
  return request;
}

void FrameReader::append(std::string_view bytes) {
  if (!status_.ok()) return;
  if (start_ > 0 && start_ == buffer_.size()) {
    buffer_.clear();
    start_ = 0;
  }
  buffer_.append(bytes.data(), bytes.size());
}

bool FrameReader::next(std::string* frame) {
  if (!status_.ok() || pending_bytes() < kPrefixBytes) return false;
  const uint32_t n = decode_length(buffer_.data() + start_);
  if (n > kMaxFrameBytes) {
    status_ = absl::DataLossError("a frame of " + std::to_string(n) + " bytes (the cap is " +
                                  std::to_string(kMaxFrameBytes) + ")");
    buffer_.clear();
    start_ = 0;
    return false;
  }
  if (pending_bytes() < kPrefixBytes + n) return false;
  frame->assign(buffer_, start_ + kPrefixBytes, n);
  start_ += kPrefixBytes + n;
  if (start_ > (1 << 20)) {  // drop consumed bytes now and then, not on every frame
    buffer_.erase(0, start_);
    start_ = 0;
  }
  return true;
}

}  // namespace scanrig::worker
