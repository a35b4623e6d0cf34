#include "animate/t_pose.h"

#include <algorithm>
#include <cmath>

#include "animate/retarget.h"
#include "model/kinematics.h"

namespace scanrig {
namespace {

// The axis-angle vector of the smallest rotation taking unit `from` onto unit `to`.
Vec3 rotation_between(Vec3 from, Vec3 to) {
  const Vec3 axis = cross(from, to);
  const double s = norm(axis), c = std::clamp(dot(from, to), -1.0, 1.0);
  if (s < 1e-12) return Vec3{};  // already along it (an arm pointing the opposite way is no rest)
  return (std::atan2(s, c) / s) * axis;
}

}  // namespace

StatusOr<TPoseRest> t_pose_rest(const TriangleMesh& rest_control, const Skeleton& skeleton) {
  if (!rest_control.has_skin() || rest_control.skin.size() != rest_control.positions.size()) {
    return absl::FailedPreconditionError("a T-pose rest needs the skinned rest control mesh");
  }
  TPoseRest out;
  out.pose = Pose::rest(skeleton);
  for (const auto& [shoulder, side] : {std::pair{kLShoulder, 1.0}, std::pair{kRShoulder, -1.0}}) {
    const JointSpec& spec = skeleton.joints[shoulder];
    if (spec.dofs.size() != 3) return absl::FailedPreconditionError("a shoulder without 3 DOFs");
    const Vec3 omega = rotation_between(normalized(spec.segment_axis), Vec3{side, 0, 0});
    // omega = sum theta_k axis_k, solved by Cramer's rule.
    const Vec3 a = spec.dofs[0].axis, b = spec.dofs[1].axis, c = spec.dofs[2].axis;
    const double det = dot(a, cross(b, c));
    if (std::abs(det) < 1e-9) {
      return absl::FailedPreconditionError("a shoulder's DOF axes are not independent");
    }
    const int k = skeleton.dof_offset(shoulder);
    out.pose.dofs[k] = dot(omega, cross(b, c)) / det;
    out.pose.dofs[k + 1] = dot(a, cross(omega, c)) / det;
    out.pose.dofs[k + 2] = dot(a, cross(b, omega)) / det;
  }
  out.control = pose_mesh(skeleton, rest_control, out.pose);
  out.rotation = global_rotations(skeleton, out.pose);
  const SkeletonState state = forward_kinematics(skeleton, out.pose);
  out.skeleton = skeleton;
  for (int j = 0; j < kJointCount; ++j)
    out.skeleton.joints[j].rest_position = state.joint_world[j].translation;
  for (const int elbow : {kLElbow, kRElbow}) {
    const Vec3 forearm = normalized(out.rotation[elbow] * skeleton.joints[elbow].segment_axis);
    out.max_forearm_tilt_rad = std::max(out.max_forearm_tilt_rad, std::asin(std::abs(forearm.y)));
  }
  return out;
}

}  // namespace scanrig
