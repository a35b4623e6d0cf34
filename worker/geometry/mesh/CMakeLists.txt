scanrig_library(scanrig_mesh
  SOURCES validate.cpp
  DEPS scanrig_core absl::strings)
