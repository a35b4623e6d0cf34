# The metrics registry's Prometheus text and the /metrics HTTP endpoint.
scanrig_test(telemetry_test
  SOURCES metrics_test.cpp
  LIBS scanrig_telemetry PkgConfig::HTTPLIB)
