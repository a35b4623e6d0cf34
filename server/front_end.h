#pragma once
// The front end: the JobService and WorkerService over gRPC, the job store, the blob store, the
// lease sweeper and grpc.health.v1, in one object. scanrig-server (server/server_main.cpp) is a
// command line around it; tests and the benchmark start it in-process.
//
//   StatusOr<ServerConfig> config = load_config("scanrig-server.json");
//   StatusOr<std::unique_ptr<FrontEnd>> fe = FrontEnd::start(*config);
//   std::printf("listening on %s\n", (*fe)->address().c_str());
//   ...                                   // on SIGTERM:
//   (*fe)->drain();                       // NOT_SERVING, no new calls, in-flight calls finish
//                                         // (cancelled after drain_grace_ms), then stopped
#include <memory>
#include <string>

#include "core/status.h"
#include "server/config.h"

namespace scanrig::service {

/// grpc.health.v1 on both ports answers for two services: "" (readiness) follows the job store,
/// NOT_SERVING while it does not answer and from the start of a drain; kLivenessService
/// (liveness) is SERVING from the start until the drain, whatever the store does.
inline constexpr const char* kLivenessService = "liveness";

class FrontEnd {
 public:
  /// Opens the store under config.data_dir (jobs.db, blobs/), binds config.listen and
  /// config.worker_listen (port 0 picks a free one) and starts serving. Writes the bound
  /// addresses to data_dir/worker.addr, then data_dir/server.addr.
  static StatusOr<std::unique_ptr<FrontEnd>> start(const ServerConfig& config);
  ~FrontEnd();
  FrontEnd(const FrontEnd&) = delete;
  FrontEnd& operator=(const FrontEnd&) = delete;

  /// "127.0.0.1:<port>" actually bound for clients (the JobService).
  const std::string& address() const;
  /// The WorkerService's own address (config.worker_listen as bound).
  const std::string& worker_address() const;
  /// The HTTP/JSON gateway's address (config.http_listen as bound); "" when it is off.
  const std::string& http_address() const;
  /// The /metrics endpoint's address (config.metrics_listen as bound; "" when not configured).
  const std::string& metrics_address() const;
  /// Stops accepting work and shuts down gracefully (idempotent). Returns when stopped.
  void drain();
  /// Blocks until drain() has finished (from another thread).
  void wait();

  struct Impl;

 private:
  explicit FrontEnd(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace scanrig::service
