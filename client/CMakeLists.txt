# The `scanrig` CLI. CLI11 is the slowest header we have (5-7 s): only the command files include
# it; the work is in libraries (worker/geometry, proto) that the commands call.
add_executable(scanrig
  main.cpp
  synth_command.cpp     # scanrig synth
  template_command.cpp  # scanrig template
  run_command.cpp       # scanrig run (the local pipeline, also the worker's child process)
  fit_command.cpp       # scanrig fit (one fit from files, for comparisons)
  evaluate_command.cpp  # scanrig evaluate (surface distances between two meshes)
  animate_command.cpp   # scanrig animate (BVH motion capture onto a result)
  service_commands.cpp) # scanrig submit / status / watch / list / cancel / fetch
target_include_directories(scanrig PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(scanrig PRIVATE scanrig_core scanrig_pipeline CLI11::CLI11 spdlog::spdlog
                                      nlohmann_json::nlohmann_json)
scanrig_warnings(scanrig)
target_link_libraries(scanrig PRIVATE scanrig_synth scanrig_model)  # scanrig synth
target_link_libraries(scanrig PRIVATE scanrig_fit scanrig_io)  # scanrig fit (client/fit_command.cpp)
target_link_libraries(scanrig PRIVATE scanrig_metrics scanrig_io)  # scanrig evaluate
target_link_libraries(scanrig PRIVATE scanrig_animate_export scanrig_animate)  # scanrig animate

# The service commands' gRPC calls (issue 7), kept out of the command files (CLI11) and out of
# the pipeline: one library the CLI links.
add_library(scanrig_service_client STATIC service_client.cpp)
target_include_directories(scanrig_service_client PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(scanrig_service_client PRIVATE scanrig_proto scanrig_service_core scanrig_io)
scanrig_warnings(scanrig_service_client)
target_link_libraries(scanrig PRIVATE scanrig_service_client)
