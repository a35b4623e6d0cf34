# Metrics for the front end and the worker (docs/architecture.md, "Metrics"): the registry and
# its Prometheus text (plain C++), the /metrics HTTP endpoint (cpp-httplib) and the per-RPC
# interceptor (gRPC). server/ and worker/ both link it; it includes neither.
add_library(scanrig_telemetry STATIC metrics.cpp metrics_server.cpp rpc_metrics.cpp)
target_include_directories(scanrig_telemetry PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(scanrig_telemetry
  PUBLIC scanrig_core
  PRIVATE PkgConfig::HTTPLIB gRPC::grpc++)
scanrig_warnings(scanrig_telemetry)
