# The worker daemon (docs/architecture.md): lease loop, child process with resource limits, scan
# pre-check. The pipeline runs in the job runner (worker/runner/), so this links no geometry.
add_library(scanrig_worker_daemon STATIC child_runner.cpp scan_precheck.cpp worker_metrics.cpp
                                         worker_loop.cpp)
target_include_directories(scanrig_worker_daemon PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(scanrig_worker_daemon
  PUBLIC scanrig_core scanrig_telemetry
  PRIVATE scanrig_proto scanrig_contract scanrig_runner_protocol gRPC::grpc++ spdlog::spdlog)
scanrig_warnings(scanrig_worker_daemon)

add_executable(scanrig-worker worker_main.cpp)
target_link_libraries(scanrig-worker PRIVATE scanrig_worker_daemon scanrig_core CLI11::CLI11
                                             spdlog::spdlog)
# build*/worker/scanrig-worker, beside build*/client/scanrig's parent, where scanrig-server
# looks for it.
set_target_properties(scanrig-worker PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/worker)
scanrig_warnings(scanrig-worker)
