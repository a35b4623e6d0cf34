#include "animate/retarget.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <random>
#include <sstream>

#include "model/humanoid_fixture.h"
#include "model/kinematics.h"
#include "support/test_data.h"

namespace scanrig {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

Eigen::Matrix3d to_eigen(const Mat3& m) {
  Eigen::Matrix3d r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r(i, j) = m(i, j);
  return r;
}

Pose random_pose(const Skeleton& s, std::mt19937& rng, double fraction) {
  Pose p = Pose::rest(s);
  int k = 0;
  for (const JointSpec& j : s.joints)
    for (const DofSpec& d : j.dofs) {
      std::uniform_real_distribution<double> u(fraction * d.lower_rad, fraction * d.upper_rad);
      p.dofs[k++] = u(rng);
    }
  std::uniform_real_distribution<double> t(-0.3, 0.3);
  p.root_translation = {t(rng), 0.5 * t(rng), t(rng)};
  return p;
}

// A BVH with our own joint names, our rest pose, in centimetres, in a world turned 180 degrees
// about Y (the subject faces -Z), playing `poses`: the truth for retargeting.
std::string bvh_from_poses(const Skeleton& s, const std::vector<Pose>& poses) {
  const Eigen::Matrix3d M = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const double cm = 100.0;
  std::ostringstream out;
  out.precision(12);
  std::vector<std::vector<int>> children(kJointCount);
  for (int j = 1; j < kJointCount; ++j) children[s.joints[j].parent].push_back(j);
  auto v = [&](Vec3 p) {
    const Eigen::Vector3d q = M * Eigen::Vector3d(p.x, p.y, p.z) * cm;
    std::ostringstream o;
    o.precision(12);
    o << q.x() << " " << q.y() << " " << q.z();
    return o.str();
  };
  std::function<void(int, int)> write = [&](int j, int depth) {
    const std::string pad(depth * 2, ' ');
    const JointSpec& js = s.joints[j];
    out << pad << (j == 0 ? "ROOT " : "JOINT ") << joint_name(j) << "\n" << pad << "{\n";
    out << pad << "  OFFSET "
        << v(j == 0 ? js.rest_position : js.rest_position - s.joints[js.parent].rest_position)
        << "\n";
    out << pad << "  CHANNELS " << (j == 0 ? "6 Xposition Yposition Zposition " : "3 ")
        << "Zrotation Xrotation Yrotation\n";
    for (int c : children[j]) write(c, depth + 1);
    if (children[j].empty()) {
      out << pad << "  End Site\n"
          << pad << "  {\n"
          << pad << "    OFFSET " << v(0.1 * js.segment_axis) << "\n"
          << pad << "  }\n";
    }
    out << pad << "}\n";
  };
  out << "HIERARCHY\n";
  write(0, 0);
  out << "MOTION\nFrames: " << poses.size() << "\nFrame Time: 0.04\n";
  for (const Pose& p : poses) {
    const auto g = global_rotations(s, p);
    for (int j = 0; j < kJointCount; ++j) {
      const int parent = s.joints[j].parent;
      const Eigen::Matrix3d local =
          parent < 0 ? to_eigen(g[j]) : (to_eigen(g[parent]).transpose() * to_eigen(g[j])).eval();
      const Eigen::Matrix3d in_file = M * local * M.transpose();
      const Eigen::Vector3d zxy = in_file.eulerAngles(2, 0, 1) * kRadToDeg;
      if (j == 0) out << v(s.joints[0].rest_position + p.root_translation) << " ";
      out << zxy.x() << " " << zxy.y() << " " << zxy.z() << " ";
    }
    out << "\n";
  }
  return out.str();
}

TEST(Retarget, RecoversKnownPosesFromAClipOfOurOwnSkeleton) {
  const Skeleton s = testing::make_test_skeleton();
  std::mt19937 rng(7);
  std::vector<Pose> truth = {Pose::rest(s)};
  for (int i = 0; i < 20; ++i) truth.push_back(random_pose(s, rng, 0.6));
  const auto clip = parse_bvh(bvh_from_poses(s, truth));
  ASSERT_TRUE(clip.ok()) << clip.status();
  const auto result = retarget(*clip, s);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->report.rig, "hanim") << "rig detection";
  EXPECT_NEAR(result->report.leg_scale, 0.01, 1e-9) << "cm -> m from the leg lengths";
  ASSERT_EQ(result->poses.size(), truth.size());
  double worst_dof = 0, worst_t = 0;
  for (size_t f = 0; f < truth.size(); ++f) {
    const Pose& got = result->poses[f];
    EXPECT_TRUE(check_pose_in_bounds(s, got).ok()) << "frame " << f;
    for (size_t k = 0; k < got.dofs.size(); ++k) {
      worst_dof = std::max(worst_dof, std::abs(got.dofs[k] - truth[f].dofs[k]));
    }
    // Horizontal travel is relative to the first frame, height relative to the ground, so
    // compare displacements between frames.
    const Vec3 dt = (got.root_translation - result->poses[0].root_translation) -
                    (truth[f].root_translation - truth[0].root_translation);
    worst_t = std::max(worst_t, norm(dt));
  }
  EXPECT_LT(worst_dof, 1e-6) << "largest DOF error (rad) recovering the clip's own poses";
  EXPECT_LT(worst_t, 1e-9) << "largest root travel error (m)";
  for (int j = 0; j < kJointCount; ++j) {
    EXPECT_LT(result->report.max_direction_error_rad[j], 1e-6) << joint_name(j);
  }
}

TEST(Retarget, UnknownRigAndBadSettingsAreClearErrors) {
  const Skeleton s = testing::make_test_skeleton();
  const auto clip = parse_bvh(R"(HIERARCHY
ROOT pelvis
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT thigh
  {
    OFFSET 1 -1 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 -4 0
    }
  }
}
MOTION
Frames: 1
Frame Time: 0.04
0 0 0 0 0 0 0 0 0
)");
  ASSERT_TRUE(clip.ok()) << clip.status();
  const auto r = retarget(*clip, s);
  ASSERT_FALSE(r.ok()) << "a rig no map covers must be refused";
  EXPECT_EQ(r.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(std::string(r.status().message()).find("no joint"), std::string::npos) << r.status();
  RetargetSettings bad;
  bad.rig = "nonesuch";
  EXPECT_EQ(retarget(*clip, s, bad).status().code(), absl::StatusCode::kNotFound);
  bad = {};
  bad.frame_step = 0;
  EXPECT_FALSE(retarget(*clip, s, bad).ok()) << "frame_step 0";
  bad = {};
  bad.lengths_m = {1, 2};
  EXPECT_FALSE(retarget(*clip, s, bad).ok()) << "wrong number of lengths";
  EXPECT_TRUE(RetargetSettings{}.validate().ok()) << "defaults must be valid";
}

// Every real clip: the rig is recognised, every pose is within bounds, the 3-DOF joints follow
// the clip's bones closely, and a walk moves the root forward at a human speed.
TEST(Retarget, EveryRealClipRetargetsWithinBounds) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  const Skeleton s = testing::make_test_skeleton();
  struct Expect {
    const char* file;
    const char* rig;
  };
  const Expect expects[] = {{"cmu_01_01.bvh", "cmu"},
                            {"cmu_02_02.bvh", "cmu-daz"},
                            {"cmu_12_03.bvh", "cmu"},
                            {"makehuman_walk1.bvh", "makehuman-1.0"},
                            {"makehuman_zombieWalk1.bvh", "makehuman-1.0"},
                            {"makehuman_tpose_default_rig.bvh", "makehuman-default"}};
  std::printf("%-34s %-18s %6s  %s\n", "clip", "rig", "frames",
              "max bone direction error (deg): root vl1 skull l_sh r_sh l_el l_hip r_hip l_kn");
  for (const Expect& e : expects) {
    const auto clip = read_bvh((data / "mocap" / e.file).string());
    ASSERT_TRUE(clip.ok()) << clip.status();
    RetargetSettings settings;
    settings.frame_step = clip->frame_count > 600 ? 8 : 2;
    const auto r = retarget(*clip, s, settings);
    ASSERT_TRUE(r.ok()) << e.file << ": " << r.status();
    EXPECT_EQ(r->report.rig, e.rig) << e.file;
    for (size_t f = 0; f < r->poses.size(); ++f) {
      const Status in = check_pose_in_bounds(s, r->poses[f]);
      ASSERT_TRUE(in.ok()) << e.file << " frame " << f << ": " << in;
    }
    const auto& err = r->report.max_direction_error_rad;
    std::printf("%-34s %-18s %6d  %5.1f %5.1f %5.1f %5.1f %5.1f %5.1f %5.1f %5.1f %5.1f\n", e.file,
                r->report.rig.c_str(), r->report.frames, err[kRoot] * kRadToDeg,
                err[kVl1] * kRadToDeg, err[kSkullbase] * kRadToDeg, err[kLShoulder] * kRadToDeg,
                err[kRShoulder] * kRadToDeg, err[kLElbow] * kRadToDeg, err[kLHip] * kRadToDeg,
                err[kRHip] * kRadToDeg, err[kLKnee] * kRadToDeg);
    std::printf("%-34s %-18s %6s  mean:", "", "", "");
    for (int j : {kRoot, kVl1, kSkullbase, kLShoulder, kRShoulder, kLElbow, kLHip, kRHip, kLKnee}) {
      std::printf(" %5.1f", r->report.mean_direction_error_rad[j] * kRadToDeg);
    }
    std::printf("\n");
    // Bones of 3-DOF joints follow the clip's exactly unless a bound is hit (the walk's hip
    // extension reaches this skeleton's -20 degree limit); hinges follow it through the solved
    // limb twist; ankles (1 DOF) lose the foot's roll.
    const auto& mean = r->report.mean_direction_error_rad;
    for (int j :
         {kRoot, kVl1, kLShoulder, kRShoulder, kLElbow, kRElbow, kLHip, kRHip, kLKnee, kRKnee}) {
      EXPECT_LT(mean[j] * kRadToDeg, 3.0)
          << e.file << ": mean bone direction error of " << joint_name(j);
    }
    for (int j : {kLAnkle, kRAnkle, kLWrist, kRWrist}) {
      EXPECT_LT(mean[j] * kRadToDeg, 15.0)
          << e.file << ": mean bone direction error of " << joint_name(j);
    }
  }
}

TEST(Retarget, CmuWalkMovesForwardAtWalkingSpeedWithFeetOnTheGround) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  const Skeleton s = testing::make_test_skeleton();
  const auto clip = read_bvh((data / "mocap" / "cmu_12_03.bvh").string());
  ASSERT_TRUE(clip.ok()) << clip.status();
  const auto r = retarget(*clip, s);
  ASSERT_TRUE(r.ok()) << r.status();
  const Vec3 travel = r->poses.back().root_translation - r->poses.front().root_translation;
  const double seconds = r->report.frame_time_s * (r->poses.size() - 1);
  const double speed = std::hypot(travel.x, travel.z) / seconds;
  EXPECT_GT(speed, 0.3) << "walking speed (m/s) of the retargeted root";
  EXPECT_LT(speed, 2.5) << "walking speed (m/s) of the retargeted root";
  // Over the clip, the lowest ankle is at our rest ankle height (the ground).
  double lowest = 1e9;
  for (const Pose& p : r->poses) {
    const SkeletonState st = forward_kinematics(s, p);
    lowest = std::min(
        {lowest, st.joint_world[kLAnkle].translation.y, st.joint_world[kRAnkle].translation.y});
  }
  EXPECT_NEAR(lowest, s.joints[kLAnkle].rest_position.y, 0.05)
      << "lowest ankle over the walk vs the rest ankle height (m)";
}

}  // namespace
}  // namespace scanrig
