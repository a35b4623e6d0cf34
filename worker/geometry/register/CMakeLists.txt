# Module register: landmarks to pose, lengths and face (docs/pipeline.md, "register").
scanrig_library(scanrig_register
  SOURCES register.cpp face_warp.cpp medial_surface.cpp
  DEPS scanrig_model scanrig_mesh scanrig_core scanrig_settings
  PRIVATE_DEPS Ceres::ceres Eigen3::Eigen spdlog::spdlog absl::strings)
