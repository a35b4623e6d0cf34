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
# nlohmann_json is public for json_fwd.hpp (level_rows_from_json).
target_link_libraries(scanrig_contract PUBLIC scanrig_core nlohmann_json::nlohmann_json
                                       PRIVATE OpenSSL::Crypto)
scanrig_warnings(scanrig_contract)

# The messages alone (protobuf, no gRPC): the job's shared messages and the worker <-> job
# runner protocol. The runner links only these, so it maps no gRPC.
add_library(scanrig_messages STATIC
  scanrig/v1/job.proto
  scanrig/v1/job_runner.proto       # worker <-> scanrig-runner (docs/job_protocol.md)
  contract/level_report_proto.cpp)  # the level table <-> LevelReport
target_link_libraries(scanrig_messages PUBLIC scanrig_contract protobuf::libprotobuf)
target_include_directories(scanrig_messages PUBLIC ${CMAKE_SOURCE_DIR})
# SYSTEM: the generated code keeps its own warnings out of our -Werror targets.
target_include_directories(scanrig_messages SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET scanrig_messages LANGUAGE cpp)

# The services and their gRPC stubs, over the messages.
add_library(scanrig_proto STATIC
  scanrig/v1/job_service.proto
  scanrig/v1/worker_service.proto
  rpc_util.cpp)  # client-side channel, deadline and retry helpers (CLI and worker)
target_link_libraries(scanrig_proto PUBLIC scanrig_messages gRPC::grpc++ absl::status)
target_include_directories(scanrig_proto PUBLIC ${CMAKE_SOURCE_DIR})  # "proto/rpc_util.h"
target_include_directories(scanrig_proto SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET scanrig_proto LANGUAGE cpp)
protobuf_generate(TARGET scanrig_proto LANGUAGE grpc
                  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
                  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>")
