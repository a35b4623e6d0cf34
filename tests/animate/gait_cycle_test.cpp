// The walk cycle the avatar files carry (animate/gait_cycle.h): it loops, stays within the
// skeleton's bounds, swings the legs and arms in opposition, and refuses bad settings and a
// skeleton without the DOFs it drives.
#include "animate/gait_cycle.h"

#include <gtest/gtest.h>

#include "model/kinematics.h"
#include "model/mannequin.h"

namespace scanrig {
namespace {

double dof(const Skeleton& s, const Pose& p, int joint) { return p.dofs[s.dof_offset(joint)]; }

TEST(GaitCycle, LoopsWithinBoundsWithLegsAndArmsInOpposition) {
  const Skeleton s = make_mannequin().skeleton;
  const StatusOr<GaitCycle> walk = gait_cycle(s);
  ASSERT_TRUE(walk.ok()) << walk.status();
  const GaitCycleSettings settings;
  ASSERT_EQ(walk->poses.size(), size_t(settings.frames) + 1);
  EXPECT_NEAR(walk->frame_time_s * settings.frames, settings.period_s, 1e-12);
  EXPECT_EQ(walk->poses.front().dofs, walk->poses.back().dofs) << "the closing key is the first";
  for (const Pose& p : walk->poses) EXPECT_TRUE(check_pose_in_bounds(s, p).ok());
  // A quarter cycle in: the left leg forward (its swing done, knee straightening), the right
  // back, each arm against its leg; the ankle, below the knee, in front of the right one.
  const Pose& quarter = walk->poses[settings.frames / 4];
  EXPECT_NEAR(dof(s, quarter, kLHip), settings.hip_swing_rad, 1e-9);
  EXPECT_NEAR(dof(s, quarter, kRHip), -settings.hip_swing_rad, 1e-9);
  EXPECT_NEAR(dof(s, quarter, kLShoulder), -settings.shoulder_swing_rad, 1e-9);
  EXPECT_GT(dof(s, quarter, kRShoulder), 0);
  EXPECT_GT(dof(s, quarter, kRElbow), dof(s, quarter, kLElbow)) << "the forward arm bends more";
  const SkeletonState posed = forward_kinematics(s, quarter);
  EXPECT_GT(posed.joint_world[kLAnkle].translation.z - posed.joint_world[kRAnkle].translation.z,
            0.2)
      << "the left foot is a stride ahead (the subject faces +Z)";
  // At the start the left leg swings forward through the vertical with its knee bent most.
  EXPECT_NEAR(dof(s, walk->poses[0], kLKnee), settings.knee_bend_rad, 1e-9);
  EXPECT_NEAR(dof(s, walk->poses[0], kRKnee), 0, 1e-9);
}

TEST(GaitCycle, RefusesBadSettingsAndAMissingDof) {
  const Skeleton s = make_mannequin().skeleton;
  GaitCycleSettings bad;
  bad.frames = 2;
  EXPECT_EQ(gait_cycle(s, bad).status().code(), absl::StatusCode::kInvalidArgument);
  bad = {};
  bad.period_s = 0;
  EXPECT_EQ(gait_cycle(s, bad).status().code(), absl::StatusCode::kInvalidArgument);
  Skeleton renamed = s;
  renamed.joints[kRKnee].dofs[0].name = "r_knee.bend";
  const Status missing = gait_cycle(renamed).status();
  EXPECT_EQ(missing.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(missing.message().find("r_knee.flexion"), std::string::npos) << missing;
}

}  // namespace
}  // namespace scanrig
