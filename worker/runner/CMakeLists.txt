# The job runner (docs/job_protocol.md): the process scanrig-worker starts for each attempt,
# with resource limits, in its own process group. It links the pipeline and the protobuf
# messages but no gRPC; the daemon links gRPC but no geometry.
add_library(scanrig_runner_protocol STATIC runner_protocol.cpp)
target_include_directories(scanrig_runner_protocol PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(scanrig_runner_protocol PUBLIC scanrig_core scanrig_messages)
scanrig_warnings(scanrig_runner_protocol)

add_executable(scanrig-runner runner_main.cpp)
target_link_libraries(scanrig-runner PRIVATE scanrig_runner_protocol scanrig_pipeline
                                             scanrig_messages)
# Beside scanrig-worker, where the worker looks for it.
set_target_properties(scanrig-runner PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/worker)
scanrig_warnings(scanrig-runner)
