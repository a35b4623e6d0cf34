# Tests of bench.
scanrig_benchmark(metrics_bench SOURCES metrics_bench.cpp LIBS scanrig_metrics)
scanrig_benchmark(io_bench SOURCES io_bench.cpp LIBS scanrig_io)
scanrig_benchmark(fit_bench SOURCES fit_bench.cpp LIBS scanrig_fit scanrig_io scanrig_metrics)
scanrig_benchmark(map_bench SOURCES map_bench.cpp LIBS scanrig_map)
scanrig_benchmark(reconstruct_bench SOURCES reconstruct_bench.cpp LIBS scanrig_reconstruct scanrig_map)
scanrig_benchmark(synth_bench SOURCES synth_bench.cpp LIBS scanrig_synth scanrig_model)
scanrig_benchmark(register_bench SOURCES register_bench.cpp LIBS scanrig_register scanrig_model)
scanrig_benchmark(service_bench SOURCES service_bench.cpp LIBS scanrig_front_end scanrig_proto scanrig_service_core)
scanrig_benchmark(queue_bench SOURCES queue_bench.cpp ../support/throwaway_postgres.cpp
  LIBS scanrig_front_end scanrig_proto scanrig_service_core SQLite::SQLite3 PostgreSQL::PostgreSQL spdlog::spdlog)
scanrig_benchmark(subjects_bench SOURCES subjects_bench.cpp LIBS scanrig_pipeline scanrig_synth scanrig_model nlohmann_json::nlohmann_json)
scanrig_benchmark(run_bench SOURCES run_bench.cpp LIBS scanrig_pipeline scanrig_synth scanrig_model nlohmann_json::nlohmann_json)
scanrig_benchmark(clothed_bench SOURCES clothed_bench.cpp LIBS scanrig_pipeline scanrig_synth scanrig_model nlohmann_json::nlohmann_json)
scanrig_benchmark(load_bench SOURCES load_bench.cpp LIBS scanrig_proto scanrig_contract gRPC::grpc++)
if(TARGET load_bench)
  target_compile_definitions(load_bench PRIVATE
    SCANRIG_SERVER_EXE="$<TARGET_FILE:scanrig-server>"
    SCANRIG_WORKER_EXE="$<TARGET_FILE:scanrig-worker>"
    SCANRIG_RUNNER_EXE="$<TARGET_FILE:scanrig-runner>"
    SCANRIG_CLI_EXE="$<TARGET_FILE:scanrig>")
  add_dependencies(load_bench scanrig-server scanrig-worker scanrig-runner scanrig)
endif()
