# Tests of the worker daemon: child runner with resource limits, scan pre-check.
