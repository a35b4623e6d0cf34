# The `scanrig` CLI. CLI11 is the slowest header we have (5-7 s): only the command files include
# it; the work is in libraries (worker/geometry, proto) that the commands call.
#
# The executable links what `fit` and `evaluate` need; the other command groups are modules
# (client/command_module.h) opened when named, so that a local command does not map and relocate
# gRPC, OpenSSL, Ceres and their BLAS for nothing (60 -> 25 ms per process start).
add_executable(scanrig
  main.cpp
  fit_command.cpp       # scanrig fit (one fit from files, for comparisons)
  evaluate_command.cpp) # scanrig evaluate (surface distances between two meshes)
target_include_directories(scanrig PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(scanrig PRIVATE scanrig_core scanrig_fit scanrig_io scanrig_metrics
                                      CLI11::CLI11 spdlog::spdlog)
scanrig_warnings(scanrig)

# scanrig synth / template / run / animate: the pipeline.
add_library(scanrig_cli_pipeline MODULE
  pipeline_commands_module.cpp
  synth_command.cpp     # scanrig synth
  template_command.cpp  # scanrig template
  run_command.cpp       # scanrig run (the local pipeline)
  animate_command.cpp)  # scanrig animate (BVH motion capture onto a result)
target_include_directories(scanrig_cli_pipeline PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(scanrig_cli_pipeline PRIVATE scanrig_core scanrig_pipeline scanrig_synth
  scanrig_model scanrig_io scanrig_animate_export scanrig_animate CLI11::CLI11 spdlog::spdlog
  nlohmann_json::nlohmann_json)
scanrig_warnings(scanrig_cli_pipeline)

# The service commands' gRPC calls (docs/architecture.md), kept out of the command files (CLI11)
# and out of the pipeline.
add_library(scanrig_service_client STATIC service_client.cpp)
target_include_directories(scanrig_service_client PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(scanrig_service_client PUBLIC scanrig_contract
                                             PRIVATE scanrig_proto scanrig_io)
scanrig_warnings(scanrig_service_client)

# scanrig submit / status / watch / list / cancel / fetch.
add_library(scanrig_cli_service MODULE
  service_commands_module.cpp
  service_commands.cpp)
target_include_directories(scanrig_cli_service PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(scanrig_cli_service PRIVATE scanrig_core scanrig_service_client scanrig_io
  CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json)
scanrig_warnings(scanrig_cli_service)

foreach(module scanrig_cli_pipeline scanrig_cli_service)
  # Only the registration function is exported; everything else stays inside the module.
  set_target_properties(${module} PROPERTIES
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
  add_dependencies(scanrig ${module})
endforeach()
target_compile_definitions(scanrig PRIVATE
  SCANRIG_CLI_PIPELINE_MODULE="$<TARGET_FILE:scanrig_cli_pipeline>"
  SCANRIG_CLI_SERVICE_MODULE="$<TARGET_FILE:scanrig_cli_service>")
