# Tests of the worker daemon: child runner with resource limits, scan pre-check, the job runner's
# framing.
scanrig_test(worker_daemon_test
  SOURCES child_runner_test.cpp runner_protocol_test.cpp worker_metrics_test.cpp
  LIBS scanrig_worker_daemon scanrig_runner_protocol scanrig_telemetry)
