#include "telemetry/rpc_metrics.h"

#include <grpcpp/support/server_interceptor.h>

#include <chrono>

namespace scanrig::telemetry {
namespace {

// gRPC's code names, as in its documentation and absl::StatusCodeToString.
const char* code_name(int code) {
  static const char* const kNames[] = {"OK",
                                       "CANCELLED",
                                       "UNKNOWN",
                                       "INVALID_ARGUMENT",
                                       "DEADLINE_EXCEEDED",
                                       "NOT_FOUND",
                                       "ALREADY_EXISTS",
                                       "PERMISSION_DENIED",
                                       "RESOURCE_EXHAUSTED",
                                       "FAILED_PRECONDITION",
                                       "ABORTED",
                                       "OUT_OF_RANGE",
                                       "UNIMPLEMENTED",
                                       "INTERNAL",
                                       "UNAVAILABLE",
                                       "DATA_LOSS",
                                       "UNAUTHENTICATED"};
  return code >= 0 && code < 17 ? kNames[code] : "UNKNOWN";
}

// One per call: the clock starts when the call is created, stops when its status is sent.
class CallTimer final : public grpc::experimental::Interceptor {
 public:
  CallTimer(RpcMetrics& metrics, const char* method)
      : metrics_(metrics), method_(method), start_(std::chrono::steady_clock::now()) {}

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    using grpc::experimental::InterceptionHookPoints;
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_STATUS)) {
      const std::chrono::duration<double> took = std::chrono::steady_clock::now() - start_;
      metrics_.record(method_, static_cast<int>(methods->GetSendStatus().error_code()),
                      took.count());
      recorded_ = true;
    }
    methods->Proceed();
  }

  ~CallTimer() override {
    // A call that ended without sending a status (the client went away first).
    if (!recorded_) {
      const std::chrono::duration<double> took = std::chrono::steady_clock::now() - start_;
      metrics_.record(method_, static_cast<int>(grpc::StatusCode::CANCELLED), took.count());
    }
  }

 private:
  RpcMetrics& metrics_;
  const char* method_;
  std::chrono::steady_clock::time_point start_;
  bool recorded_ = false;
};

class CallTimerFactory final : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit CallTimerFactory(RpcMetrics& metrics) : metrics_(metrics) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override {
    return new CallTimer(metrics_, info->method());
  }

 private:
  RpcMetrics& metrics_;
};

}  // namespace

RpcMetrics::RpcMetrics(MetricsRegistry& registry)
    : duration_(registry.histogram("scanrig_rpc_duration_seconds",
                                   "Server-side duration of an RPC, from its start to its status "
                                   "(streams and long-polls included)",
                                   {"method"}, kLatencyBucketsSeconds)),
      total_(registry.counter("scanrig_rpc_total", "RPCs ended, by method and status code",
                              {"method", "code"})) {}

std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>>
RpcMetrics::interceptor_creators() {
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> creators;
  creators.push_back(std::make_unique<CallTimerFactory>(*this));
  return creators;
}

void RpcMetrics::record(const char* method, int status_code, double seconds) {
  const std::string name = method != nullptr ? method : "unknown";
  duration_.observe({name}, seconds);
  total_.add({name, code_name(status_code)});
}

}  // namespace scanrig::telemetry
