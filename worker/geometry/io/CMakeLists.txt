# Module io: Draco, PLY and OBJ readers and writers; every reader validates untrusted bytes.
scanrig_library(scanrig_io
  SOURCES scan.cpp scan_extent.cpp ply_io.cpp obj_io.cpp draco_io.cpp mesh_file.cpp
  DEPS scanrig_mesh scanrig_core scanrig_settings absl::strings absl::status absl::statusor
  PRIVATE_DEPS draco::draco spdlog::spdlog fmt::fmt)
