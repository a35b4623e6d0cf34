#include "proto/rpc_util.h"

#include <random>
#include <thread>

#include "core/file_io.h"

namespace scanrig::rpc {

namespace {
// A PEM file, "" when it cannot be read (gRPC then refuses the credentials, naming them).
std::string read_pem(const std::string& path) { return read_file(path).value_or(""); }
}  // namespace

std::shared_ptr<grpc::Channel> make_channel(const std::string& address,
                                            const std::string& tls_ca_file,
                                            const std::string& tls_cert_file,
                                            const std::string& tls_key_file) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(4 << 20);
  args.SetMaxSendMessageSize(4 << 20);
  // A target naming several front ends ("ipv4:10.0.0.2:7443,10.0.0.3:7443", or a DNS name
  // with several addresses) spreads calls over those that answer; one that is down is
  // skipped, and with_retry retries the UNAVAILABLE call that hit it.
  args.SetLoadBalancingPolicyName("round_robin");
  if (tls_ca_file.empty()) {
    return grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args);
  }
  grpc::SslCredentialsOptions ssl;
  ssl.pem_root_certs = read_pem(tls_ca_file);
  if (!tls_cert_file.empty()) {
    ssl.pem_cert_chain = read_pem(tls_cert_file);
    ssl.pem_private_key = read_pem(tls_key_file);
  }
  return grpc::CreateCustomChannel(address, grpc::SslCredentials(ssl), args);
}

void prepare(grpc::ClientContext& ctx, const CallOptions& options) {
  if (!options.token.empty()) ctx.AddMetadata("authorization", "Bearer " + options.token);
  ctx.set_deadline(std::chrono::system_clock::now() + options.timeout);
}

std::chrono::milliseconds backoff_delay(int retry, const CallOptions& options) {
  thread_local std::mt19937_64 rng{std::random_device{}()};
  const int shift = std::min(retry, 20);
  const auto cap =
      std::min<int64_t>(options.initial_backoff.count() << shift, options.max_backoff.count());
  std::uniform_int_distribution<int64_t> pick(0, std::max<int64_t>(cap, 0));
  return std::chrono::milliseconds(pick(rng));
}

grpc::Status with_retry(const std::function<grpc::Status(grpc::ClientContext&)>& call,
                        const CallOptions& options) {
  grpc::Status status;
  for (int attempt = 0; attempt < std::max(1, options.max_attempts); ++attempt) {
    if (attempt > 0) std::this_thread::sleep_for(backoff_delay(attempt - 1, options));
    grpc::ClientContext ctx;
    prepare(ctx, options);
    status = call(ctx);
    if (status.error_code() != grpc::StatusCode::UNAVAILABLE) return status;
  }
  return status;
}

absl::Status to_absl(const grpc::Status& status) {
  return absl::Status(static_cast<absl::StatusCode>(status.error_code()), status.error_message());
}

std::string code_name(grpc::StatusCode code) {
  return absl::StatusCodeToString(static_cast<absl::StatusCode>(code));
}

}  // namespace scanrig::rpc
