// Feet on the ground and no snap through a real walk (animate/foot_contact.h, the reference-
// frame detection of animate/bvh.h and retarget's drop_reference_frame).
#include "animate/foot_contact.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "animate/bvh.h"
#include "animate/retarget.h"
#include "animate/walk_clips.h"
#include "model/kinematics.h"
#include "model/mannequin.h"
#include "support/test_data.h"

namespace scanrig {
namespace {

// A one-joint clip: frame f's knee angle (degrees) is `angles[f]`.
std::string knee_clip(const std::vector<double>& angles) {
  std::string bvh =
      "HIERARCHY\nROOT hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition "
      "Zrotation Xrotation Yrotation\n  JOINT knee\n  {\n    OFFSET 0 -40 0\n    CHANNELS 3 "
      "Zrotation Xrotation Yrotation\n    End Site\n    {\n      OFFSET 0 -40 0\n    }\n  }\n}\n"
      "MOTION\nFrames: " +
      std::to_string(angles.size()) + "\nFrame Time: 0.1\n";
  for (double a : angles) bvh += "0 90 0 0 0 0 " + std::to_string(a) + " 0 0\n";
  return bvh;
}

TEST(FootContact, BvhReferenceFramesBeforeTheMotionAreDetected) {
  // Frame 0 stands still in the reference pose, frames 1.. rotate the joint by 1 degree a frame
  // from 60 degrees on: the first step is a 60-degree jump.
  std::vector<double> angles = {0};
  for (int f = 1; f < 12; ++f) angles.push_back(60 + f);
  auto clip = parse_bvh(knee_clip(angles));
  ASSERT_TRUE(clip.ok()) << clip.status();
  EXPECT_EQ(reference_lead_in_frames(*clip), 1);
  EXPECT_NEAR(bvh_frame_change_rad(*clip, 0, 1), 61 * M_PI / 180, 1e-9);
  // A glitch later in the clip (a 90-degree flip and back) does not hide it.
  angles[8] += 90;
  clip = parse_bvh(knee_clip(angles));
  ASSERT_TRUE(clip.ok());
  EXPECT_EQ(reference_lead_in_frames(*clip), 1);
  // A blend from the reference pose into the motion over three frames: all three go.
  angles = {0, 25, 50, 75};
  for (int f = 4; f < 14; ++f) angles.push_back(72 + f);
  clip = parse_bvh(knee_clip(angles));
  ASSERT_TRUE(clip.ok());
  EXPECT_EQ(reference_lead_in_frames(*clip), 3);
  // The motion without the reference frame: nothing to drop.
  angles.clear();
  for (int f = 1; f < 12; ++f) angles.push_back(60 + f);
  clip = parse_bvh(knee_clip(angles));
  ASSERT_TRUE(clip.ok());
  EXPECT_EQ(reference_lead_in_frames(*clip), 0);
}

// The walk clips' lead-ins, read off the files: cmu_12_03 starts with a T-pose frame; cmu_02_02
// with a near-rest pose its arms leave at 20-31 degrees per 120 Hz frame for four frames (the
// elbow then jumped 100.7 degrees in the first 30 Hz step); makehuman_walk1 starts in motion.
int known_lead_in(const std::string& file) {
  if (file == "cmu_12_03.bvh") return 1;
  if (file == "cmu_02_02.bvh") return 4;
  return 0;
}

TEST(FootContact, WalkClipsKeepTheStandingFootOnTheFloorWithoutJumps) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  const Template tmpl = make_mannequin();
  const Skeleton& s = tmpl.skeleton;
  std::printf("%-22s %6s %5s %9s %9s %9s %9s %9s %7s\n", "clip", "frames", "lead", "float_cm",
              "sink_cm", "after_cm", "jump_deg", "clip_deg", "limited");
  for (testing::WalkClip& walk : testing::retargeted_walks(data, s)) {
    const char* file = walk.file.c_str();
    const BvhClip* clip = &walk.clip;
    const RetargetSettings& rs = walk.settings;
    RetargetResult* motion = &walk.motion;
    EXPECT_EQ(motion->report.dropped_reference_frames, known_lead_in(walk.file))
        << file << ": the reference frames before the motion";
    const auto planted = plant_feet(s, tmpl.mesh, &motion->poses);
    ASSERT_TRUE(planted.ok()) << planted.status();

    double worst_standing = 0, worst_sink = 0;
    const auto feet = testing::foot_heights(s, tmpl.mesh, motion->poses, planted->floor_y_m);
    for (size_t f = 0; f < feet.size(); ++f) {
      worst_standing = std::max(worst_standing, std::abs(feet[f].standing_m));
      worst_sink = std::max(worst_sink, -feet[f].other_m);
      EXPECT_LT(std::abs(feet[f].standing_m), 0.01)
          << file << " frame " << f << ": the standing foot (m)";
    }
    EXPECT_LT(worst_sink, 0.01) << file << ": the swinging foot never sinks into the floor";

    // Frame-to-frame rotation of every joint (global) against the clip's own largest one over
    // its motion (from the first frame after the known lead-in, at the same frame step).
    double ours = 0, theirs = 0;
    const int first = known_lead_in(walk.file);
    for (size_t f = 0; f + 1 < motion->poses.size(); ++f) {
      ours = std::max(ours, max_joint_step_rad(s, motion->poses[f], motion->poses[f + 1]));
      const int fa = first + int(f) * rs.frame_step;
      theirs = std::max(theirs, bvh_frame_change_rad(*clip, fa, fa + rs.frame_step));
    }
    std::printf("%-22s %6zu %5d %9.2f %9.2f %9.3f %9.3f %9.3f %7d\n", file, motion->poses.size(),
                motion->report.dropped_reference_frames, 100 * planted->max_float_before_m,
                100 * planted->max_sink_before_m, 100 * worst_standing, ours * 180 / M_PI,
                theirs * 180 / M_PI, motion->report.limited_frames);
    EXPECT_NEAR(motion->report.clip_max_step_rad, theirs, 1e-12) << file;
    EXPECT_LE(ours, theirs + 1e-6) << file << ": a joint jumps more than the clip ever does";
  }
}

}  // namespace
}  // namespace scanrig
