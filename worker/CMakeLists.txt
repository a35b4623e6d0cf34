add_subdirectory(geometry)
add_subdirectory(daemon)    # scanrig-worker: lease loop, child runner (issue 7)
