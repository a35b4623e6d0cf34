#include "model/kinematics.h"

#include <gtest/gtest.h>

#include <random>

#include "model/humanoid_fixture.h"

namespace scanrig {
namespace {

using testing::make_test_mesh;
using testing::make_test_skeleton;
using testing::random_pose;

double max_abs_diff(const Mat3& a, const Mat3& b) {
  double m = 0;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m = std::max(m, std::abs(a(r, c) - b(r, c)));
  return m;
}

TEST(KinematicsTest, RotationExpIsARotationAboutItsAxis) {
  const Vec3 axis = normalized(Vec3{1, 2, -0.5});
  const Mat3 r = rotation_exp(0.7 * axis);
  EXPECT_LT(max_abs_diff(r * r.transposed(), Mat3::identity()), 1e-14) << "R is orthonormal";
  EXPECT_LT(norm(r * axis - axis), 1e-14) << "the axis is fixed";
  const Vec3 perp = normalized(cross(axis, Vec3{0, 0, 1}));
  EXPECT_NEAR(dot(r * perp, perp), std::cos(0.7), 1e-14) << "the angle is |omega|";
  EXPECT_LT(max_abs_diff(rotation_exp({0, 0, 0}), Mat3::identity()), 0.0 + 1e-300) << "exp(0) = I";
}

TEST(KinematicsTest, RotationExpDerivativeMatchesFiniteDifferences) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  // Large, moderate, small (Taylor branch) and exactly zero rotations.
  for (double scale : {2.5, 1.0, 0.1, 5e-3, 1e-6, 0.0}) {
    for (int trial = 0; trial < 5; ++trial) {
      const Vec3 w = scale * Vec3{n(rng), n(rng), n(rng)};
      for (int k = 0; k < 3; ++k) {
        const double h = 1e-6;
        Vec3 wp = w, wm = w;
        wp[k] += h;
        wm[k] -= h;
        const Mat3 fd = (1.0 / (2 * h)) * (rotation_exp(wp) + (-1.0) * rotation_exp(wm));
        EXPECT_LT(max_abs_diff(rotation_exp_derivative(w, k), fd), 1e-8)
            << "d exp / d omega_" << k << " at |omega| ~ " << scale;
      }
    }
  }
}

TEST(KinematicsTest, RestPoseReproducesRestSkeletonAndMesh) {
  testing::HumanoidPoints pts;
  const Skeleton s = make_test_skeleton(&pts);
  const TriangleMesh rest = make_test_mesh(s, pts);
  const Pose p = Pose::rest(s);
  const SkeletonState st = forward_kinematics(s, p);
  for (int j = 0; j < kJointCount; ++j) {
    EXPECT_LT(distance(st.joint_world[j].translation, s.joints[j].rest_position), 1e-14)
        << "joint " << joint_name(j) << " moved in the rest pose";
  }
  const TriangleMesh posed = pose_mesh(s, rest, p);
  ASSERT_EQ(posed.positions.size(), rest.positions.size()) << "vertex count preserved";
  double worst = 0;
  for (size_t i = 0; i < rest.positions.size(); ++i) {
    worst = std::max(worst, distance(posed.positions[i], rest.positions[i]));
  }
  EXPECT_LT(worst, 1e-14) << "the default pose must reproduce the rest mesh";
  EXPECT_EQ(posed.faces, rest.faces) << "faces carried over";
  EXPECT_EQ(posed.normals.size(), rest.positions.size()) << "normals recomputed per vertex";
}

TEST(KinematicsTest, LengthsStretchAlongTheSegment) {
  testing::HumanoidPoints pts;
  const Skeleton s = make_test_skeleton(&pts);
  Pose p = Pose::rest(s);
  p.lengths_m[kForearm] = 0.31;
  p.lengths_m[kThigh] = 0.52;
  p.lengths_m[kHand] = 0.2;
  p.dofs[s.dof_offset(kLElbow)] = 1.0;  // lengths hold in any pose
  p.dofs[s.dof_offset(kRHip)] = 0.5;
  const SkeletonState st = forward_kinematics(s, p);
  auto pos = [&](int j) { return st.joint_world[j].translation; };
  EXPECT_NEAR(distance(pos(kLElbow), pos(kLWrist)), 0.31, 1e-12) << "left forearm length";
  EXPECT_NEAR(distance(pos(kRElbow), pos(kRWrist)), 0.31, 1e-12) << "right = left forearm";
  EXPECT_NEAR(distance(pos(kLHip), pos(kLKnee)), 0.52, 1e-12) << "left thigh length";
  EXPECT_NEAR(distance(pos(kRHip), pos(kRKnee)), 0.52, 1e-12) << "right thigh length";
  const Vec3 tip = bone_point(s, st, kLWrist, pts.l_hand_tip);
  EXPECT_NEAR(distance(pos(kLWrist), tip), 0.2, 1e-12) << "hand length via its site";
  EXPECT_NEAR(distance(pos(kLShoulder), pos(kLElbow)), s.length_groups[kUpperArm].rest_length_m,
              1e-12)
      << "untouched groups keep their rest length";
}

TEST(KinematicsTest, RootMotionIsRigid) {
  testing::HumanoidPoints pts;
  const Skeleton s = make_test_skeleton(&pts);
  const TriangleMesh rest = make_test_mesh(s, pts);
  Pose p = Pose::rest(s);
  p.dofs[0] = 0.4;
  p.dofs[1] = -1.1;
  p.dofs[2] = 0.3;
  p.root_translation = {1, 2, 3};
  const std::vector<Vec3> x = skin_positions(s, rest, p);
  for (size_t i = 1; i < x.size(); i += 37) {
    EXPECT_NEAR(distance(x[i], x[0]), distance(rest.positions[i], rest.positions[0]), 1e-12)
        << "root motion changed the distance of vertex " << i << " to vertex 0";
  }
}

// Central differences of bone_point / skinned_point over every parameter.
template <typename F>
void expect_jacobian_matches(const Skeleton& s, const Pose& pose, const PointJacobian& jac,
                             F point_of, const std::string& what) {
  const std::vector<double> v = pose.to_vector();
  ASSERT_EQ(jac.cols, static_cast<int>(v.size())) << what << ": Jacobian width";
  for (size_t c = 0; c < v.size(); ++c) {
    const double h = 1e-6;
    std::vector<double> vp = v, vm = v;
    vp[c] += h;
    vm[c] -= h;
    const Vec3 fd =
        (point_of(Pose::from_vector(s, vp)) - point_of(Pose::from_vector(s, vm))) / (2 * h);
    for (int r = 0; r < 3; ++r) {
      EXPECT_NEAR(jac(r, static_cast<int>(c)), fd[r], 2e-7)
          << what << ": d/d parameter " << c << " row " << r;
    }
  }
}

TEST(KinematicsTest, BonePointJacobianMatchesFiniteDifferences) {
  testing::HumanoidPoints pts;
  const Skeleton s = make_test_skeleton(&pts);
  std::mt19937 rng(11);
  std::vector<Pose> poses;
  for (int i = 0; i < 4; ++i) poses.push_back(random_pose(s, rng));
  Pose tiny = random_pose(s, rng);
  for (double& d : tiny.dofs) d *= 1e-6;  // near-zero rotations take the Taylor branch
  poses.push_back(tiny);
  poses.push_back(Pose::rest(s));
  for (size_t pi = 0; pi < poses.size(); ++pi) {
    for (int joint : {kRoot, kSkullbase, kLWrist, kRWrist, kLAnkle, kRKnee, kRSternoclavicular}) {
      const Vec3 rest_point = s.joints[joint].rest_position + Vec3{0.03, -0.02, 0.05};
      const PointJacobian jac = bone_point_jacobian(s, poses[pi], joint, rest_point);
      expect_jacobian_matches(
          s, poses[pi], jac,
          [&](const Pose& p) { return bone_point(s, forward_kinematics(s, p), joint, rest_point); },
          "pose " + std::to_string(pi) + " bone " + std::string(joint_name(joint)));
    }
  }
}

TEST(KinematicsTest, SkinnedPointJacobianMatchesFiniteDifferences) {
  testing::HumanoidPoints pts;
  const Skeleton s = make_test_skeleton(&pts);
  const TriangleMesh rest = make_test_mesh(s, pts);
  std::mt19937 rng(5);
  for (int trial = 0; trial < 3; ++trial) {
    const Pose pose = random_pose(s, rng);
    for (size_t i = 3; i < rest.positions.size(); i += 97) {
      const PointJacobian jac = skinned_point_jacobian(s, pose, rest.skin[i], rest.positions[i]);
      expect_jacobian_matches(
          s, pose, jac,
          [&](const Pose& p) {
            return skinned_point(s, forward_kinematics(s, p), rest.skin[i], rest.positions[i]);
          },
          "vertex " + std::to_string(i));
      // skinned_point and skin_positions agree.
      const std::vector<Vec3> all = skin_positions(s, rest, pose);
      EXPECT_LT(distance(all[i], skinned_point(s, forward_kinematics(s, pose), rest.skin[i],
                                               rest.positions[i])),
                1e-13)
          << "skin_positions and skinned_point disagree at vertex " << i;
    }
  }
}

}  // namespace
}  // namespace scanrig
