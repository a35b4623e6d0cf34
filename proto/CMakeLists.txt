# Wire formats (scanrig/v1/*.proto) and their generated library (docs/architecture.md).
# One library, built once: the generated gRPC code is slow to compile (6 s per .grpc.pb.cc).
# protobuf_generate puts -I and the outputs relative to this folder (CMAKE_CURRENT_SOURCE_DIR),
# so the generated headers are included as "scanrig/v1/job.pb.h".
# The job's contract as plain C++ (no gRPC, no protobuf): ids, digests, the protocol's
# constants, the retry classification and the typed per-level table. server/, worker/ and
# client/ depend on it instead of on each other.
add_library(scanrig_contract STATIC
  contract/sha256.cpp
  contract/job_contract.cpp
  contract/level_report.cpp)
target_include_directories(scanrig_contract PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(scanrig_contract PUBLIC scanrig_core
                                       PRIVATE OpenSSL::Crypto nlohmann_json::nlohmann_json)
scanrig_warnings(scanrig_contract)

add_library(scanrig_proto STATIC
  scanrig/v1/job.proto
  scanrig/v1/job_service.proto
  scanrig/v1/worker_service.proto
  rpc_util.cpp   # client-side channel, deadline and retry helpers (CLI and worker)
  contract/level_report_proto.cpp)  # the level table <-> LevelReport
target_link_libraries(scanrig_proto PUBLIC scanrig_contract protobuf::libprotobuf gRPC::grpc++
                                           absl::status)
target_include_directories(scanrig_proto PUBLIC ${CMAKE_SOURCE_DIR})  # "proto/rpc_util.h"
# SYSTEM: the generated code keeps its own warnings out of our -Werror targets.
target_include_directories(scanrig_proto SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET scanrig_proto LANGUAGE cpp)
protobuf_generate(TARGET scanrig_proto LANGUAGE grpc
                  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
                  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>")
