# The front end: services, job store, blob store, auth, scheduler (docs/architecture.md).
#
# scanrig_service_core: the plain C++ core (no gRPC): job store, blob store, queue logic,
# auth and config. Tests drive it without a network; the worker and the CLI use its ids and
# SHA-256 helper.
add_library(scanrig_service_core STATIC
  job_record.cpp
  sqlite_job_store.cpp
  pg_connection.cpp
  pg_job_store.cpp
  pg_blob_store.cpp
  pg_listener.cpp
  blob_store.cpp
  job_queue.cpp
  limits.cpp
  storage_budget.cpp
  retention.cpp
  idle_cutter.cpp
  upload_sessions.cpp
  front_end_metrics.cpp
  config.cpp)
target_include_directories(scanrig_service_core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(scanrig_service_core
  PUBLIC scanrig_core scanrig_contract scanrig_telemetry
  PRIVATE scanrig_settings SQLite::SQLite3 PostgreSQL::PostgreSQL nlohmann_json::nlohmann_json spdlog::spdlog)
scanrig_warnings(scanrig_service_core)

# The HTTP server wrapper (server/http/): routes, CORS, JSON errors; generic, for the HTTP/JSON
# gateway and any other HTTP endpoint of the front end.
add_subdirectory(http)

# The gRPC front end as a library (tests and the benchmark start it in-process) ...
add_library(scanrig_front_end STATIC services.cpp job_streams.cpp submit_header.cpp
                                     http_gateway.cpp front_end.cpp)
target_link_libraries(scanrig_front_end
  PUBLIC scanrig_service_core
  PRIVATE scanrig_proto scanrig_http gRPC::grpc++ spdlog::spdlog nlohmann_json::nlohmann_json)
scanrig_warnings(scanrig_front_end)

# ... and the scanrig-server executable.
add_executable(scanrig-server server_main.cpp)
target_link_libraries(scanrig-server PRIVATE scanrig_front_end scanrig_core CLI11::CLI11
                                             spdlog::spdlog)
scanrig_warnings(scanrig-server)
