# Module animate (paper 6.2; docs/pipeline.md, "animate"): BVH motion capture, retargeting onto
# the control skeleton, rigged glTF export with the displacement extension, animated reconstruction.
scanrig_library(scanrig_animate
  SOURCES bvh.cpp retarget.cpp animate_detail.cpp foot_contact.cpp humanoid_names.cpp loop_clip.cpp t_pose.cpp gait_cycle.cpp
  DEPS scanrig_core scanrig_model scanrig_reconstruct
  PRIVATE_DEPS absl::strings Eigen3::Eigen)

# The rigged export and `scanrig animate` on a result folder: its own library because it links OpenImageIO (through the displacement
# PNG) and tinygltf, which binaries that only animate need not load.
scanrig_library(scanrig_animate_export
  SOURCES export_glb.cpp animate_result.cpp normal_map.cpp
  DEPS scanrig_animate scanrig_model scanrig_map scanrig_render scanrig_mesh
  PRIVATE_DEPS absl::strings Eigen3::Eigen TinyGLTF::TinyGLTF scanrig_map_image_io scanrig_io scanrig_imageio
               nlohmann_json::nlohmann_json draco::draco)
