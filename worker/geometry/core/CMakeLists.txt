scanrig_library(scanrig_core
  SOURCES log.cpp status.cpp
  DEPS absl::status absl::statusor
  PRIVATE_DEPS spdlog::spdlog)
target_include_directories(scanrig_core PUBLIC ${SCANRIG_GEOMETRY_ROOT})
