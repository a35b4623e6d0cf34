# Paper section 6.1: Metro-style surface distances (Eq. 22-23).
scanrig_library(scanrig_metrics
  SOURCES closest_point_index.cpp surface_distance.cpp
  DEPS scanrig_mesh scanrig_settings
  PRIVATE_DEPS embree spdlog::spdlog Threads::Threads)
