#pragma once
// Forward kinematics, linear blend skinning and their analytic derivatives (paper Eq. 1-3, with
// the along-axis length model documented in model/skeleton.h).
#include <array>
#include <vector>

#include "mesh/triangle_mesh.h"
#include "model/skeleton.h"

namespace scanrig {

/// World transform of every joint: `linear` is the global rotation G_j, `translation` the joint
/// centre p_j. `scale[j]` is the along-axis stretch S_j of bone j.
struct SkeletonState {
  std::array<Transform, kJointCount> joint_world;
  std::array<Mat3, kJointCount> stretch;
  /// For every DOF k (Pose::dofs order), the world-frame angular velocity of its joint's frame
  /// per unit theta_k: u_k = G_parent * J_l(omega_j) * axis_k (J_l the exp map's left
  /// Jacobian), so a point q carried by the joint or below moves as dq/dtheta_k = u_k x (q - p_j).
  std::vector<Vec3> dof_world_axis;
  /// The length scales s_g = lengths_m[g] / rest_length_g.
  std::array<double, kLengthGroupCount> length_scale{};
};

SkeletonState forward_kinematics(const Skeleton& skeleton, const Pose& pose);

/// Position of a point rigidly carried by bone `joint` whose rest position is `rest_point`:
/// p_j + G_j S_j (rest_point - o_j).
Vec3 bone_point(const Skeleton& skeleton, const SkeletonState& state, int joint, Vec3 rest_point);

/// Eq. 1: every vertex of `rest` (positions + skin) posed by `pose`.
std::vector<Vec3> skin_positions(const Skeleton& skeleton, const TriangleMesh& rest,
                                 const Pose& pose);

/// The rest mesh posed: positions skinned, normals recomputed, everything else carried over.
TriangleMesh pose_mesh(const Skeleton& skeleton, const TriangleMesh& rest, const Pose& pose);

/// d(point)/d(parameters) as a 3 x parameter_count row-major matrix (Pose::to_vector order).
struct PointJacobian {
  std::vector<double> d;  ///< d[r * cols + c]
  int cols = 0;
  double operator()(int r, int c) const { return d[r * cols + c]; }
};

/// Analytic Jacobian of bone_point() with respect to all pose parameters.
PointJacobian bone_point_jacobian(const Skeleton& skeleton, const Pose& pose, int joint,
                                  Vec3 rest_point);

/// Analytic Jacobian of one skinned vertex (Eq. 1) with respect to all pose parameters.
PointJacobian skinned_point_jacobian(const Skeleton& skeleton, const Pose& pose,
                                     const SkinInfluences& influences, Vec3 rest_point);

/// The fast path for optimisers: adds `weight` * d(bone_point)/d(parameters) into `jacobian`
/// (3 x parameter_count, row-major, Pose::to_vector order) from an already computed state, so
/// one forward_kinematics() serves every landmark of an evaluation.
void accumulate_bone_point_jacobian(const Skeleton& skeleton, const SkeletonState& state, int joint,
                                    Vec3 rest_point, double weight, double* jacobian);

/// Skinned position (Eq. 1) of one rest point from an already computed state.
Vec3 skinned_point(const Skeleton& skeleton, const SkeletonState& state,
                   const SkinInfluences& influences, Vec3 rest_point);

/// exp([omega]x) (Rodrigues) and its derivative with respect to omega_k (Gallego & Yezzi 2015).
Mat3 rotation_exp(Vec3 omega);
Mat3 rotation_exp_derivative(Vec3 omega, int k);

}  // namespace scanrig
