#pragma once
// An optional T-pose rest for engines that expect one (retargeting tools and humanoid avatars
// take the bind pose as a T-pose). Our templates stand in an A-pose; t_pose_rest turns each
// upper arm (kLShoulder, kRShoulder) by the smallest rotation that lays it along the subject's
// left / right (+X / -X), forearms and hands following as at rest, skins the rest control mesh
// into that pose and moves the joints with it. A file written with this rest has identity joint
// rotations in the T-pose, so its animation rotations are re-expressed (export_glb.h,
// GlbExportSettings::rest_rotations): with G_j the joint's global rotation in the T-pose,
// r'_j = G_parent r_j G_j^-1, which poses every joint exactly where the A-pose rest does.
#include <array>

#include "core/status.h"
#include "core/vec.h"
#include "mesh/triangle_mesh.h"
#include "model/skeleton.h"

namespace scanrig {

struct TPoseRest {
  TriangleMesh control;  ///< the rest control skinned into the T-pose, normals recomputed
  Skeleton skeleton;     ///< the joints' rest positions moved there; DOFs as the template's
  std::array<Mat3, kJointCount> rotation;  ///< G_j: each joint's global rotation A -> T
  Pose pose;                               ///< the T-pose in the template's DOFs
  /// Largest angle between a forearm and the horizontal in the T-pose, rad (the template's
  /// elbows are kept as at rest).
  double max_forearm_tilt_rad = 0;
};

/// The T-pose rest of `rest_control` (with skin) on `skeleton`. Errors: a mesh without skin, a
/// shoulder whose 3 DOF axes are not independent.
StatusOr<TPoseRest> t_pose_rest(const TriangleMesh& rest_control, const Skeleton& skeleton);

}  // namespace scanrig
