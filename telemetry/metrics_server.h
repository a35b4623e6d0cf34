#pragma once
// The /metrics endpoint: an HTTP server (cpp-httplib) on a port of its own that answers
// GET /metrics with the registry's Prometheus text, so scrapes never share threads or a port
// with the gRPC services. Anything else is 404.
//
//   MetricsRegistry registry;
//   StatusOr<std::unique_ptr<MetricsServer>> m = MetricsServer::start("0.0.0.0:9464", registry);
//   std::printf("metrics on http://%s/metrics\n", (*m)->address().c_str());
//   ...
//   m->reset();   // stops listening; in-flight scrapes finish first
#include <memory>
#include <string>

#include "core/status.h"
#include "telemetry/metrics.h"

namespace scanrig::telemetry {

class MetricsServer {
 public:
  /// Binds `listen` ("host:port"; port 0 picks a free one) and serves until destroyed. The
  /// registry must outlive the server. InvalidArgument for a malformed address, Unavailable
  /// when it cannot be bound.
  static StatusOr<std::unique_ptr<MetricsServer>> start(const std::string& listen,
                                                        MetricsRegistry& registry);
  ~MetricsServer();
  MetricsServer(const MetricsServer&) = delete;
  MetricsServer& operator=(const MetricsServer&) = delete;

  /// "host:port" as bound.
  const std::string& address() const;

  struct Impl;

 private:
  explicit MetricsServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace scanrig::telemetry
