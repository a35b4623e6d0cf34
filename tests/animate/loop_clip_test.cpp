// A clean loop (animate/loop_clip.h): across the seam no joint turns more than the clip's own
// largest frame-to-frame change, on a synthetic cycle cut off-period and on real walk clips.
#include "animate/loop_clip.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "animate/bvh.h"
#include "animate/foot_contact.h"
#include "animate/retarget.h"
#include "animate/walk_clips.h"
#include "model/mannequin.h"
#include "support/test_data.h"

namespace scanrig {
namespace {

// The largest joint step between consecutive frames of `poses`, and across the seam.
std::pair<double, double> steps(const Skeleton& s, const std::vector<Pose>& poses) {
  double inside = 0;
  for (size_t f = 0; f + 1 < poses.size(); ++f)
    inside = std::max(inside, max_joint_step_rad(s, poses[f], poses[f + 1]));
  return {inside, max_joint_step_rad(s, poses.back(), poses.front())};
}

// A walk-like cycle of period 1 s at 30 Hz, 1.3 periods long (the cut falls mid-stride), with a
// drift in the elbow so that even the best-matching frame is not the first one again.
std::vector<Pose> cycle(const Skeleton& s) {
  std::vector<Pose> poses;
  for (int f = 0; f < 39; ++f) {
    const double t = f / 30.0, w = 2 * M_PI * t;
    Pose p = Pose::rest(s);
    p.dofs[s.dof_offset(kLHip)] = 0.4 * std::sin(w);
    p.dofs[s.dof_offset(kRHip)] = -0.4 * std::sin(w);
    p.dofs[s.dof_offset(kLKnee)] = 0.4 + 0.4 * std::sin(w + 1);
    p.dofs[s.dof_offset(kLElbow)] = 0.3 + 0.2 * t;
    p.root_translation = {0, 0.02 * std::cos(2 * w), 1.2 * t};
    poses.push_back(p);
  }
  return poses;
}

TEST(LoopClip, SyntheticCycleCutMidStrideLoopsWithoutAJump) {
  const Skeleton s = make_mannequin().skeleton;
  for (const bool trim : {true, false}) {
    std::vector<Pose> poses = cycle(s);
    const auto [clip_max, seam_before] = steps(s, poses);
    ASSERT_GT(seam_before, 3 * clip_max) << "the cut clip jumps at its seam";
    LoopSettings ls;
    ls.trim_to_best_match = trim;
    ls.blend_s = 0.3;
    const auto report = make_loop(s, 1 / 30.0, &poses, ls);
    ASSERT_TRUE(report.ok()) << report.status();
    const auto [inside, seam] = steps(s, poses);
    EXPECT_NEAR(report->seam_step_before_rad, seam_before, 1e-12);
    EXPECT_NEAR(report->seam_step_after_rad, seam, 1e-12);
    EXPECT_LE(seam, clip_max) << "trim " << trim << ": the seam jumps more than the clip does";
    EXPECT_LE(inside, clip_max * 1.5) << "trim " << trim << ": the blend adds a jump";
    EXPECT_EQ(report->frames, int(poses.size()));
    if (trim) {
      EXPECT_LT(report->frames, 39) << "trimmed where the cycle comes back to its start";
      EXPECT_GE(report->frames, 20) << "within the second half";
    } else {
      EXPECT_EQ(report->frames, 39);
    }
    EXPECT_EQ(report->blend_frames, 9);
    for (const Pose& p : poses) {
      const Status in_bounds = check_pose_in_bounds(s, p);
      ASSERT_TRUE(in_bounds.ok()) << in_bounds;
    }
    // The root's travel is root motion, left alone; its height loops.
    EXPECT_NEAR(poses.back().root_translation.z, 1.2 * (poses.size() - 1) / 30.0, 1e-12);
  }
}

TEST(LoopClip, RejectsShortClipsAndBadSettings) {
  const Skeleton s = make_mannequin().skeleton;
  std::vector<Pose> three(3, Pose::rest(s));
  EXPECT_EQ(make_loop(s, 1 / 30.0, &three).status().code(), absl::StatusCode::kInvalidArgument);
  std::vector<Pose> poses = cycle(s);
  LoopSettings ls;
  ls.blend_s = 0;
  EXPECT_FALSE(make_loop(s, 1 / 30.0, &poses, ls).ok());
  EXPECT_FALSE(make_loop(s, 0, &poses).ok());
  poses[2].dofs.pop_back();
  EXPECT_FALSE(make_loop(s, 1 / 30.0, &poses).ok()) << "a frame with the wrong DOF count";
}

TEST(LoopClip, WalkClipsLoopWithoutAJumpAndTheirFeetCanBePlanted) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  const Template tmpl = make_mannequin();
  const Skeleton& s = tmpl.skeleton;
  std::printf("%-22s %7s %7s %9s %9s %9s %9s\n", "clip", "frames", "looped", "clip_deg", "seam_was",
              "seam_deg", "step_deg");
  for (testing::WalkClip& walk : testing::retargeted_walks(data, s)) {
    const char* file = walk.file.c_str();
    RetargetResult* motion = &walk.motion;
    const double clip_max = steps(s, motion->poses).first;
    const auto loop = make_loop(s, motion->report.frame_time_s, &motion->poses);
    ASSERT_TRUE(loop.ok()) << file << ": " << loop.status();
    const auto planted = plant_feet(s, tmpl.mesh, &motion->poses);
    ASSERT_TRUE(planted.ok()) << planted.status();
    const auto feet = testing::foot_heights(s, tmpl.mesh, motion->poses, planted->floor_y_m);
    for (size_t f = 0; f < feet.size(); ++f) {
      EXPECT_LT(std::abs(feet[f].standing_m), 0.01)
          << file << " frame " << f << " of the loop: the standing foot (m)";
      EXPECT_GT(feet[f].other_m, -0.01) << file << " frame " << f << ": the other foot sinks";
    }
    const auto [inside, seam] = steps(s, motion->poses);
    std::printf("%-22s %7d %7d %9.2f %9.2f %9.2f %9.2f\n", file, loop->frames_before, loop->frames,
                clip_max * 180 / M_PI, loop->seam_step_before_rad * 180 / M_PI, seam * 180 / M_PI,
                inside * 180 / M_PI);
    EXPECT_LE(seam, clip_max) << file << ": a joint jumps across the seam more than the clip does";
    EXPECT_LE(inside, clip_max) << file << ": the blend makes a step larger than the clip's";
    EXPECT_GT(loop->frames, loop->frames_before / 2) << file;
  }
}

}  // namespace
}  // namespace scanrig
