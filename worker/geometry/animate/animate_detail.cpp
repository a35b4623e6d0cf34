#include "animate/animate_detail.h"

#include "absl/strings/str_cat.h"
#include "map/control_surface.h"
#include "mesh/normals.h"
#include "model/kinematics.h"

namespace scanrig {

StatusOr<DetailAnimator> DetailAnimator::create(const TriangleMesh& rest_control,
                                                const Skeleton& skeleton,
                                                const DisplacementImage& image, int level) {
  if (!rest_control.has_skin() || rest_control.skin.size() != rest_control.positions.size()) {
    return absl::FailedPreconditionError(
        "the control mesh has no skin (one set of bone weights per vertex): it cannot be "
        "animated");
  }
  SCANRIG_RETURN_IF_ERROR(validate_skeleton(skeleton));
  for (size_t i = 0; i < rest_control.skin.size(); ++i) {
    for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
      const int bone = rest_control.skin[i].bone[k];
      if (rest_control.skin[i].weight[k] != 0 && (bone < 0 || bone >= kJointCount)) {
        return absl::InvalidArgumentError(absl::StrCat("vertex ", i, " is weighted to bone ", bone,
                                                       ", not one of the ", int(kJointCount),
                                                       " joints"));
      }
    }
  }
  SCANRIG_RETURN_IF_ERROR(validate_control_mesh(rest_control));
  DetailAnimator a;
  a.control_ = rest_control;
  a.skeleton_ = skeleton;
  SCANRIG_ASSIGN_OR_RETURN(a.rest_, reconstruct_level(rest_control, image, level));
  return a;
}

StatusOr<AnimatedFrame> DetailAnimator::pose(const Pose& pose) const {
  if (static_cast<int>(pose.dofs.size()) != skeleton_.dof_count()) {
    return absl::InvalidArgumentError(absl::StrCat("the pose has ", pose.dofs.size(),
                                                   " DOFs, the skeleton ", skeleton_.dof_count()));
  }
  SCANRIG_RETURN_IF_ERROR(check_pose_in_bounds(skeleton_, pose));
  AnimatedFrame frame;
  frame.control = pose_mesh(skeleton_, control_, pose);
  SCANRIG_ASSIGN_OR_RETURN(const std::vector<Vec3> normals, control_vertex_normals(frame.control));
  frame.detail = rest_.mesh;
  for (size_t i = 0; i < rest_.binding.size(); ++i) {
    frame.detail.positions[i] = normal_volume_point(frame.control, normals, rest_.binding[i]);
  }
  compute_vertex_normals(frame.detail);
  return frame;
}

}  // namespace scanrig
