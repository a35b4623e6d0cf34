#include "model/kinematics.h"

#include <cmath>

#include "mesh/normals.h"

namespace scanrig {
namespace {

// Coefficients of exp([w]x) = I + A K + B K^2 and of its left Jacobian J_l = I + B K + E K^2
// (K = [w]x, t = |w|). Below t = 1e-2 the closed forms lose digits to cancellation, so their
// Taylor series take over (truncation error < 1e-16 there).
struct ExpCoefficients {
  double a, b, e;
};

ExpCoefficients exp_coefficients(double t) {
  const double t2 = t * t;
  if (t < 1e-2) {
    return {1.0 - t2 / 6.0 + t2 * t2 / 120.0, 0.5 - t2 / 24.0 + t2 * t2 / 720.0,
            1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0};
  }
  const double s = std::sin(t), c = std::cos(t);
  return {s / t, (1.0 - c) / t2, (t - s) / (t2 * t)};
}

Mat3 left_jacobian(Vec3 omega) {
  const ExpCoefficients k = exp_coefficients(norm(omega));
  const Mat3 w = skew(omega);
  return Mat3::identity() + k.b * w + k.e * (w * w);
}

Vec3 joint_omega(const JointSpec& spec, const double* theta) {
  Vec3 w;
  for (size_t k = 0; k < spec.dofs.size(); ++k) w += theta[k] * spec.dofs[k].axis;
  return w;
}

Mat3 stretch_matrix(Vec3 axis, double scale) {
  return Mat3::identity() + (scale - 1.0) * outer(axis, axis);
}

}  // namespace

Mat3 rotation_exp(Vec3 omega) {
  const ExpCoefficients k = exp_coefficients(norm(omega));
  const Mat3 w = skew(omega);
  return Mat3::identity() + k.a * w + k.b * (w * w);
}

Mat3 rotation_exp_derivative(Vec3 omega, int k) {
  // d exp(w) / d w_k = [J_l(w) e_k]x exp(w): a perturbation of w rotates the result on the left
  // by the left Jacobian's column (Gallego & Yezzi 2015, equivalent closed form).
  const Vec3 u = left_jacobian(omega).col(k);
  return skew(u) * rotation_exp(omega);
}

SkeletonState forward_kinematics(const Skeleton& skeleton, const Pose& pose) {
  SkeletonState state;
  state.dof_world_axis.resize(pose.dofs.size());
  for (int g = 0; g < kLengthGroupCount; ++g) {
    state.length_scale[g] = pose.lengths_m[g] / skeleton.length_groups[g].rest_length_m;
  }
  int offset = 0;
  for (int j = 0; j < kJointCount; ++j) {
    const JointSpec& spec = skeleton.joints[j];
    const int ndof = static_cast<int>(spec.dofs.size());
    const Vec3 omega = ndof > 0 && offset + ndof <= static_cast<int>(pose.dofs.size())
                           ? joint_omega(spec, &pose.dofs[offset])
                           : Vec3{};
    Mat3 parent_linear;
    Vec3 position;
    if (spec.parent < 0) {
      position = spec.rest_position + pose.root_translation;
    } else {
      const int p = spec.parent;
      parent_linear = state.joint_world[p].linear;
      position = state.joint_world[p].translation +
                 parent_linear *
                     (state.stretch[p] * (spec.rest_position - skeleton.joints[p].rest_position));
    }
    state.joint_world[j].linear = parent_linear * rotation_exp(omega);
    state.joint_world[j].translation = position;
    state.stretch[j] = stretch_matrix(spec.segment_axis, state.length_scale[spec.length_group]);
    if (ndof > 0 && offset + ndof <= static_cast<int>(pose.dofs.size())) {
      const Mat3 gj = parent_linear * left_jacobian(omega);
      for (int k = 0; k < ndof; ++k) state.dof_world_axis[offset + k] = gj * spec.dofs[k].axis;
    }
    offset += ndof;
  }
  return state;
}

Vec3 bone_point(const Skeleton& skeleton, const SkeletonState& state, int joint, Vec3 rest_point) {
  const Transform& t = state.joint_world[joint];
  return t.translation +
         t.linear * (state.stretch[joint] * (rest_point - skeleton.joints[joint].rest_position));
}

Vec3 skinned_point(const Skeleton& skeleton, const SkeletonState& state,
                   const SkinInfluences& influences, Vec3 rest_point) {
  Vec3 x;
  for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
    const double w = influences.weight[k];
    if (w == 0.0) continue;
    x += w * bone_point(skeleton, state, influences.bone[k], rest_point);
  }
  return x;
}

std::vector<Vec3> skin_positions(const Skeleton& skeleton, const TriangleMesh& rest,
                                 const Pose& pose) {
  const SkeletonState state = forward_kinematics(skeleton, pose);
  // Per bone, x -> A_b x + c_b with A_b = G_b S_b and c_b = p_b - A_b o_b: 12 multiply-adds per
  // influence instead of recomposing the transform for every vertex.
  std::array<Mat3, kJointCount> a;
  std::array<Vec3, kJointCount> c;
  for (int b = 0; b < kJointCount; ++b) {
    a[b] = state.joint_world[b].linear * state.stretch[b];
    c[b] = state.joint_world[b].translation - a[b] * skeleton.joints[b].rest_position;
  }
  std::vector<Vec3> out(rest.positions.size());
  const bool skinned = rest.skin.size() == rest.positions.size();
  for (size_t i = 0; i < rest.positions.size(); ++i) {
    const Vec3 x0 = rest.positions[i];
    if (!skinned) {
      // Without weights every vertex rides on the root (what a rigid scan would do).
      out[i] = a[kRoot] * x0 + c[kRoot];
      continue;
    }
    const SkinInfluences& s = rest.skin[i];
    Vec3 x;
    for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
      const double w = s.weight[k];
      const int b = s.bone[k];
      if (w == 0.0 || b < 0 || b >= kJointCount) continue;
      x += w * (a[b] * x0 + c[b]);
    }
    out[i] = x;
  }
  return out;
}

TriangleMesh pose_mesh(const Skeleton& skeleton, const TriangleMesh& rest, const Pose& pose) {
  TriangleMesh out = rest;
  out.positions = skin_positions(skeleton, rest, pose);
  compute_vertex_normals(out);
  return out;
}

void accumulate_bone_point_jacobian(const Skeleton& skeleton, const SkeletonState& state, int joint,
                                    Vec3 rest_point, double weight, double* jacobian) {
  const int ndof = static_cast<int>(state.dof_world_axis.size());
  const int cols = 3 + ndof + kLengthGroupCount;
  auto add = [&](int col, Vec3 v) {
    jacobian[col] += weight * v.x;
    jacobian[cols + col] += weight * v.y;
    jacobian[2 * cols + col] += weight * v.z;
  };
  const Vec3 q = bone_point(skeleton, state, joint, rest_point);
  for (int r = 0; r < 3; ++r) jacobian[r * cols + r] += weight;

  // q = p_root + sum over the chain m = joint, parent(joint), ..., root of G_m S_m d_m with
  // d_joint = rest_point - o_joint and d_m = o_child - o_m for the ancestors.
  Vec3 d = rest_point - skeleton.joints[joint].rest_position;
  for (int m = joint; m >= 0; m = skeleton.joints[m].parent) {
    const JointSpec& spec = skeleton.joints[m];
    const Transform& t = state.joint_world[m];
    // Rotations of m move everything downstream of p_m rigidly about p_m.
    const int first = skeleton.dof_offset(m);
    const Vec3 arm = q - t.translation;
    for (size_t k = 0; k < spec.dofs.size(); ++k) {
      add(3 + first + static_cast<int>(k), cross(state.dof_world_axis[first + k], arm));
    }
    // S_m = I + (s_g - 1) a a^T, so d(G_m S_m d)/d l_g = G_m a (a . d) / rest_length_g.
    const int g = spec.length_group;
    const double coef = dot(spec.segment_axis, d) / skeleton.length_groups[g].rest_length_m;
    if (coef != 0.0) add(3 + ndof + g, coef * (t.linear * spec.segment_axis));
    if (spec.parent >= 0) d = spec.rest_position - skeleton.joints[spec.parent].rest_position;
  }
}

PointJacobian bone_point_jacobian(const Skeleton& skeleton, const Pose& pose, int joint,
                                  Vec3 rest_point) {
  const SkeletonState state = forward_kinematics(skeleton, pose);
  PointJacobian j;
  j.cols = pose.parameter_count();
  j.d.assign(3 * j.cols, 0.0);
  accumulate_bone_point_jacobian(skeleton, state, joint, rest_point, 1.0, j.d.data());
  return j;
}

PointJacobian skinned_point_jacobian(const Skeleton& skeleton, const Pose& pose,
                                     const SkinInfluences& influences, Vec3 rest_point) {
  const SkeletonState state = forward_kinematics(skeleton, pose);
  PointJacobian j;
  j.cols = pose.parameter_count();
  j.d.assign(3 * j.cols, 0.0);
  for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
    if (influences.weight[k] == 0.0) continue;
    accumulate_bone_point_jacobian(skeleton, state, influences.bone[k], rest_point,
                                   influences.weight[k], j.d.data());
  }
  return j;
}

}  // namespace scanrig
