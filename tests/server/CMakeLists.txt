# Tests of the front end's core (no network) and of its gRPC services in-process.
scanrig_test(service_store_test
  SOURCES job_store_test.cpp blob_store_test.cpp job_queue_test.cpp storage_test.cpp
          upload_sessions_test.cpp config_test.cpp
          ../support/throwaway_postgres.cpp
  LIBS scanrig_service_core SQLite::SQLite3 PostgreSQL::PostgreSQL)

scanrig_test(http_server_test SOURCES http_server_test.cpp
  LIBS scanrig_http nlohmann_json::nlohmann_json)
