# Tests of integration: the service with real processes on 127.0.0.1 (docs/architecture.md).
scanrig_test(service_integration_test
  SOURCES service_test.cpp service_hardening_test.cpp service_storage_test.cpp service_abuse_test.cpp
          service_postgres_test.cpp service_metrics_test.cpp deploy_files_test.cpp service_cluster.cpp
          ../support/throwaway_postgres.cpp
  LIBS scanrig_proto scanrig_service_core nlohmann_json::nlohmann_json PostgreSQL::PostgreSQL
       PkgConfig::HTTPLIB
  LABELS integration)
# The HTTP/JSON gateway (docs/http_api.md) against the same processes.
scanrig_test(http_gateway_test
  SOURCES http_gateway_test.cpp service_cluster.cpp
  LIBS scanrig_proto scanrig_service_core scanrig_http nlohmann_json::nlohmann_json
  LABELS integration)
# The web page (web/) in headless Chromium through puppeteer-core (web_page.js), against the same
# processes; screenshots and the page's report in build/test-outputs/web_page/.
scanrig_test(web_page_test
  SOURCES web_page_test.cpp service_cluster.cpp
  LIBS scanrig_proto scanrig_service_core nlohmann_json::nlohmann_json PkgConfig::HTTPLIB
  LABELS integration)
target_compile_definitions(web_page_test PRIVATE SCANRIG_BINARY_DIR="${CMAKE_BINARY_DIR}")
foreach(t service_integration_test http_gateway_test web_page_test)
  target_compile_definitions(${t} PRIVATE
    SCANRIG_SERVER_EXE="$<TARGET_FILE:scanrig-server>"
    SCANRIG_WORKER_EXE="$<TARGET_FILE:scanrig-worker>"
    SCANRIG_RUNNER_EXE="$<TARGET_FILE:scanrig-runner>"
    SCANRIG_CLI_EXE="$<TARGET_FILE:scanrig>")
  add_dependencies(${t} scanrig-server scanrig-worker scanrig-runner scanrig)
endforeach()
