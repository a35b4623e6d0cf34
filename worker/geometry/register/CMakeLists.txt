# Module register: see DESIGN.md section 2.
scanrig_library(scanrig_register
  SOURCES register.cpp face_warp.cpp medial_surface.cpp
  DEPS scanrig_model scanrig_mesh scanrig_core
  PRIVATE_DEPS Ceres::ceres Eigen3::Eigen spdlog::spdlog absl::strings)
