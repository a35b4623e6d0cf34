# Module animate (DESIGN.md 2, paper 6.2): BVH motion capture, retargeting onto the control
# skeleton, rigged glTF export with the displacement extension, animated reconstruction.
scanrig_library(scanrig_animate
  SOURCES bvh.cpp retarget.cpp animate_detail.cpp
  DEPS scanrig_core scanrig_model scanrig_reconstruct
  PRIVATE_DEPS absl::strings Eigen3::Eigen)
