// RegisterSettings::validate, apart from the algorithm so that a front end can check a job's
// settings without linking the stage (the scanrig_settings library).
#include "register/register.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace scanrig {

Status RegisterSettings::validate() const {
  auto positive = [](double v, const char* name) -> Status {
    if (!std::isfinite(v) || !(v > 0)) {
      return absl::InvalidArgumentError(
          absl::StrCat("register setting ", name, " = ", v, " must be positive and finite"));
    }
    return absl::OkStatus();
  };
  if (max_iterations < 1 || max_iterations > 10000) {
    return absl::InvalidArgumentError(absl::StrCat(
        "register setting max_iterations = ", max_iterations, " is not in [1, 10000]"));
  }
  SCANRIG_RETURN_IF_ERROR(positive(function_tolerance, "function_tolerance"));
  SCANRIG_RETURN_IF_ERROR(positive(facial_pose_weight, "facial_pose_weight"));
  SCANRIG_RETURN_IF_ERROR(positive(prior_weight, "prior_weight"));
  SCANRIG_RETURN_IF_ERROR(positive(length_bound_tolerance, "length_bound_tolerance"));
  SCANRIG_RETURN_IF_ERROR(positive(min_landmark_separation_m, "min_landmark_separation_m"));
  SCANRIG_RETURN_IF_ERROR(positive(max_joint_rms_mm, "max_joint_rms_mm"));
  SCANRIG_RETURN_IF_ERROR(positive(warp_anchor_distance_m, "warp_anchor_distance_m"));
  SCANRIG_RETURN_IF_ERROR(positive(voxel_size_m, "voxel_size_m"));
  SCANRIG_RETURN_IF_ERROR(positive(max_ray_distance_m, "max_ray_distance_m"));
  if (max_warp_anchors < 0 || max_warp_anchors > 1000) {
    return absl::InvalidArgumentError("register setting max_warp_anchors must be in [0, 1000]");
  }
  if (closing_radius_voxels < 0 || closing_radius_voxels > 20) {
    return absl::InvalidArgumentError("register setting closing_radius_voxels must be in [0, 20]");
  }
  if (max_voxels < 1000) {
    return absl::InvalidArgumentError("register setting max_voxels must be at least 1000");
  }
  return absl::OkStatus();
}

}  // namespace scanrig
