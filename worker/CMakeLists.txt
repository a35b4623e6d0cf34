add_subdirectory(geometry)
add_subdirectory(daemon)    # scanrig-worker: lease loop, child runner (docs/job_protocol.md)
