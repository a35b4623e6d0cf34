# Tests of the worker daemon: child runner with resource limits, scan pre-check.
scanrig_test(worker_daemon_test
  SOURCES child_runner_test.cpp
  LIBS scanrig_worker_daemon)
