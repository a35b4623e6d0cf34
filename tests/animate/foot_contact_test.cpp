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

double rotation_angle(const Mat3& r) {
  return std::acos(std::clamp(0.5 * (r(0, 0) + r(1, 1) + r(2, 2) - 1.0), -1.0, 1.0));
}

TEST(FootContact, BvhWithAReferenceFrameFirstIsDetected) {
  // Frame 0 stands still in the reference pose, frames 1.. rotate the joint by 1 degree a frame
  // from 60 degrees on: the first step is a 60-degree jump.
  std::string bvh =
      "HIERARCHY\nROOT hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition "
      "Zrotation Xrotation Yrotation\n  JOINT knee\n  {\n    OFFSET 0 -40 0\n    CHANNELS 3 "
      "Zrotation Xrotation Yrotation\n    End Site\n    {\n      OFFSET 0 -40 0\n    }\n  }\n}\n"
      "MOTION\nFrames: 6\nFrame Time: 0.1\n0 90 0 0 0 0 0 0 0\n";
  for (int f = 1; f < 6; ++f) bvh += "0 90 0 0 0 0 " + std::to_string(60 + f) + " 0 0\n";
  auto clip = parse_bvh(bvh);
  ASSERT_TRUE(clip.ok()) << clip.status();
  EXPECT_TRUE(starts_with_reference_frame(*clip));
  EXPECT_NEAR(bvh_frame_change_rad(*clip, 0, 1), 61 * M_PI / 180, 1e-9);
  // The same motion without the still first frame: nothing to drop.
  bvh.replace(bvh.find("Frames: 6"), 9, "Frames: 5");
  bvh.erase(bvh.find("0 90 0 0 0 0 0 0 0\n"), 19);
  clip = parse_bvh(bvh);
  ASSERT_TRUE(clip.ok()) << clip.status();
  EXPECT_FALSE(starts_with_reference_frame(*clip));
}

TEST(FootContact, WalkClipsKeepTheStandingFootOnTheFloorWithoutJumps) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  const Template tmpl = make_mannequin();
  const Skeleton& s = tmpl.skeleton;
  std::printf("%-22s %6s %5s %9s %9s %9s %9s %9s\n", "clip", "frames", "ref", "float_cm", "sink_cm",
              "after_cm", "jump_deg", "clip_deg");
  for (testing::WalkClip& walk : testing::retargeted_walks(data, s)) {
    const char* file = walk.file.c_str();
    const BvhClip* clip = &walk.clip;
    const RetargetSettings& rs = walk.settings;
    RetargetResult* motion = &walk.motion;
    const auto planted = plant_feet(s, tmpl.mesh, &motion->poses);
    ASSERT_TRUE(planted.ok()) << planted.status();

    // Left and right foot vertices as plant_feet picks them.
    std::vector<int> feet[2];
    for (int v = 0; v < tmpl.mesh.vertex_count(); ++v)
      for (int k = 0; k < 4; ++k) {
        if (tmpl.mesh.skin[v].weight[k] < 0.5) continue;
        if (tmpl.mesh.skin[v].bone[k] == kLAnkle) feet[0].push_back(v);
        if (tmpl.mesh.skin[v].bone[k] == kRAnkle) feet[1].push_back(v);
      }
    double worst_standing = 0, worst_sink = 0;
    for (size_t f = 0; f < motion->poses.size(); ++f) {
      const auto low = lowest_foot_points(s, tmpl.mesh, feet[0], feet[1], motion->poses[f]);
      const double standing = std::min(low[0], low[1]) - planted->floor_y_m;
      const double other = std::max(low[0], low[1]) - planted->floor_y_m;
      worst_standing = std::max(worst_standing, std::abs(standing));
      worst_sink = std::max(worst_sink, -other);
      EXPECT_LT(std::abs(standing), 0.01) << file << " frame " << f << ": the standing foot (m)";
    }
    EXPECT_LT(worst_sink, 0.01) << file << ": the swinging foot never sinks into the floor";

    // Frame-to-frame rotation of every joint (global) against the clip's own largest one over
    // the frames used.
    double ours = 0, theirs = 0;
    const int first = motion->report.dropped_reference_frame ? 1 : 0;
    for (size_t f = 0; f + 1 < motion->poses.size(); ++f) {
      const auto a = global_rotations(s, motion->poses[f]);
      const auto b = global_rotations(s, motion->poses[f + 1]);
      for (int j = 0; j < kJointCount; ++j)
        ours = std::max(ours, rotation_angle(a[j].transposed() * b[j]));
      const int fa = first + int(f) * rs.frame_step;
      theirs = std::max(theirs, bvh_frame_change_rad(*clip, fa, fa + rs.frame_step));
    }
    std::printf("%-22s %6zu %5s %9.2f %9.2f %9.3f %9.1f %9.1f\n", file, motion->poses.size(),
                motion->report.dropped_reference_frame ? "drop" : "-",
                100 * planted->max_float_before_m, 100 * planted->max_sink_before_m,
                100 * worst_standing, ours * 180 / M_PI, theirs * 180 / M_PI);
    // 0.02 rad (~1 degree): the swing onto the clip's bone direction and the DOF projection
    // shift single frames by a fraction of a degree.
    EXPECT_LE(ours, theirs + 0.02) << file << ": a joint jumps more than the clip ever does";
  }
}

}  // namespace
}  // namespace scanrig
