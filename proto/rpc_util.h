#pragma once
// Client-side helpers shared by the CLI and the worker: channels, per-call metadata and
// deadlines, and the one retry policy (only UNAVAILABLE, exponential backoff with full jitter).
//
//   auto channel = scanrig::rpc::make_channel("127.0.0.1:7443", /*tls_ca_file=*/"");
//   auto stub = scanrig::v1::JobService::NewStub(channel);
//   scanrig::v1::Job job;
//   grpc::Status s = scanrig::rpc::with_retry([&](grpc::ClientContext& ctx) {
//     return stub->GetJob(&ctx, request, &job);
//   }, {.token = token, .timeout = std::chrono::seconds(10)});
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <functional>
#include <memory>
#include <string>

#include "absl/status/status.h"

namespace scanrig::rpc {

/// A channel to `address`: "host:port", or a gRPC target naming several front ends that share
/// one queue ("ipv4:10.0.0.2:7443,10.0.0.3:7443", "dns:///scanrig.internal:7443"), balanced
/// round robin over those that answer. TLS when `tls_ca_file` names a PEM root certificate,
/// presenting the client certificate `tls_cert_file` / `tls_key_file` when given (mTLS).
std::shared_ptr<grpc::Channel> make_channel(const std::string& address,
                                            const std::string& tls_ca_file = "",
                                            const std::string& tls_cert_file = "",
                                            const std::string& tls_key_file = "");

struct CallOptions {
  std::string token;                               ///< bearer token; "" sends none
  std::chrono::milliseconds timeout{10'000};       ///< deadline of each attempt
  int max_attempts = 5;                            ///< tries on UNAVAILABLE
  std::chrono::milliseconds initial_backoff{200};  ///< doubled each retry
  std::chrono::milliseconds max_backoff{5'000};
};

/// Sets the authorization metadata and the deadline.
void prepare(grpc::ClientContext& ctx, const CallOptions& options);

/// Runs `call` with a fresh prepared context per attempt; retries only UNAVAILABLE.
grpc::Status with_retry(const std::function<grpc::Status(grpc::ClientContext&)>& call,
                        const CallOptions& options);

/// Sleep before retry number `retry` (0-based): uniform in [0, min(initial * 2^retry, max)].
std::chrono::milliseconds backoff_delay(int retry, const CallOptions& options);

/// grpc::Status -> absl::Status (the codes are the same numbers).
absl::Status to_absl(const grpc::Status& status);
/// "UNAVAILABLE", "INVALID_ARGUMENT", ...
std::string code_name(grpc::StatusCode code);

}  // namespace scanrig::rpc
