add_subdirectory(geometry)
add_subdirectory(runner)    # scanrig-runner: one attempt's pipeline (docs/job_protocol.md)
add_subdirectory(daemon)    # scanrig-worker: lease loop, child runner (docs/job_protocol.md)
