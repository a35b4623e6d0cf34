scanrig_library(scanrig_core
  SOURCES file_io.cpp huge_page_heap.cpp log.cpp plugin.cpp status.cpp
  DEPS absl::status absl::statusor
  PRIVATE_DEPS spdlog::spdlog ${CMAKE_DL_LIBS})
target_include_directories(scanrig_core PUBLIC ${SCANRIG_GEOMETRY_ROOT})
