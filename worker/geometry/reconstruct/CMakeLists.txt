# Paper section 5 end and 6.3: uniform levels 0-4 and adaptive (crack-free) subdivision.
scanrig_library(scanrig_reconstruct
  SOURCES reconstruct.cpp adaptive.cpp
  DEPS scanrig_map scanrig_settings)
