#pragma once
// Per-RPC metrics of a gRPC server, taken by a server interceptor, so that every method of
// every service (grpc.health.v1 included) is counted in one place and no handler has to:
//   scanrig_rpc_duration_seconds{method}   histogram, from the call's start to its status
//   scanrig_rpc_total{method,code}         counter by the status code sent
//
//   MetricsRegistry registry;
//   RpcMetrics rpc(registry);                       // declares the two families
//   grpc::ServerBuilder builder;
//   builder.experimental().SetInterceptorCreators(rpc.interceptor_creators());
#include <memory>
#include <vector>

#include "telemetry/metrics.h"

namespace grpc::experimental {
class ServerInterceptorFactoryInterface;
}  // namespace grpc::experimental

namespace scanrig::telemetry {

class RpcMetrics {
 public:
  explicit RpcMetrics(MetricsRegistry& registry);

  /// One factory per call; for ServerBuilder::experimental().SetInterceptorCreators. The
  /// factories refer to this object, which must outlive the server.
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>>
  interceptor_creators();

  /// What the interceptor records when a call ends (public for the interceptor; tests call it).
  void record(const char* method, int status_code, double seconds);

 private:
  HistogramFamily& duration_;
  CounterFamily& total_;
};

}  // namespace scanrig::telemetry
