#include "animate/bvh.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include "core/file_io.h"
#include "support/test_data.h"
#include "support/tiny_bvh.h"

namespace scanrig {
namespace {

constexpr const char* kTiny = testing::kTinyBvh;

std::string replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "test setup: '" << from << "' not in the text";
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

int real_joint_count(const BvhClip& clip) {
  int n = 0;
  for (const BvhJoint& j : clip.joints) n += j.end_site ? 0 : 1;
  return n;
}

TEST(Bvh, ParsesHierarchyChannelsAndMotion) {
  auto clip = parse_bvh(kTiny);
  ASSERT_TRUE(clip.ok()) << clip.status();
  ASSERT_EQ(clip->joints.size(), 3u) << "hips, spine and spine/End";
  EXPECT_EQ(clip->joints[2].name, "spine/End") << "end sites are named after their parent";
  EXPECT_TRUE(clip->joints[2].end_site);
  EXPECT_EQ(clip->joints[1].parent, 0);
  EXPECT_EQ(clip->channel_count, 9);
  EXPECT_EQ(clip->joints[1].first_channel, 6);
  EXPECT_EQ(clip->frame_count, 2);
  EXPECT_DOUBLE_EQ(clip->frame_time_s, 0.5);
  EXPECT_EQ(clip->joints[0].channels[3], BvhChannel::kZrotation);
  EXPECT_DOUBLE_EQ(clip->value(1, 6), 90.0);
}

TEST(Bvh, ForwardKinematicsComposesChannelsInFileOrder) {
  auto clip = parse_bvh(kTiny);
  ASSERT_TRUE(clip.ok()) << clip.status();
  const BvhFramePose rest = bvh_frame_pose(*clip, -1);
  EXPECT_NEAR(distance(rest.position[2], Vec3{0, 3, 0}), 0, 1e-12) << "rest end site";
  const BvhFramePose f1 = bvh_frame_pose(*clip, 1);
  // Root at (1,2,3), turned 90 deg about Z: its +Y axis now points to -X, so the spine
  // origin is at (0,2,3). The spine turns 90 deg about its own X, which is still world X:
  // the end site offset (0,2,0) goes to (0,0,2) in the root frame, then Rz maps it to (0,0,2).
  EXPECT_NEAR(distance(f1.position[1], Vec3{0, 2, 3}), 0, 1e-12) << "spine origin, frame 1";
  EXPECT_NEAR(distance(f1.position[2], Vec3{0, 2, 5}), 0, 1e-12) << "end site, frame 1";
}

TEST(Bvh, EulerOrderMatters) {
  // ZXY vs XYZ give different rotations for the same numbers: the order is read, not assumed.
  std::string zxy = kTiny;
  std::string xyz =
      replace(kTiny, "Zrotation Xrotation Yrotation", "Xrotation Yrotation Zrotation");
  zxy = replace(zxy, "1 2 3 90 0 0 90 0 0", "0 0 0 30 40 50 0 0 0");
  xyz = replace(xyz, "1 2 3 90 0 0 90 0 0", "0 0 0 30 40 50 0 0 0");
  auto a = parse_bvh(zxy), b = parse_bvh(xyz);
  ASSERT_TRUE(a.ok() && b.ok());
  const Mat3 ra = bvh_frame_pose(*a, 1).rotation[0], rb = bvh_frame_pose(*b, 1).rotation[0];
  const Mat3 expect_a = axis_rotation(2, 30) * axis_rotation(0, 40) * axis_rotation(1, 50);
  const Mat3 expect_b = axis_rotation(0, 30) * axis_rotation(1, 40) * axis_rotation(2, 50);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(ra(r, c), expect_a(r, c), 1e-12) << "ZXY composition";
      EXPECT_NEAR(rb(r, c), expect_b(r, c), 1e-12) << "XYZ composition";
    }
}

struct Malformed {
  const char* what;
  std::string text;
  absl::StatusCode code;
  const char* message_part;
};

TEST(Bvh, RejectsMalformedInputWithClearErrors) {
  const std::string t = kTiny;
  const std::vector<Malformed> cases = {
      {"empty", "", absl::StatusCode::kInvalidArgument, "HIERARCHY"},
      {"misspelt keyword", replace(t, "OFFSET 0 1 0", "OFSET 0 1 0"),
       absl::StatusCode::kInvalidArgument, "expected OFFSET, found 'OFSET'"},
      {"unknown channel", replace(t, "Xrotation Yrotation Zrotation", "Xrotation Wrotation Z"),
       absl::StatusCode::kInvalidArgument, "'Wrotation'"},
      {"missing channels", replace(t, "    CHANNELS 3 Xrotation Yrotation Zrotation\n", ""),
       absl::StatusCode::kInvalidArgument, "has no CHANNELS"},
      {"channel count too big", replace(t, "CHANNELS 3", "CHANNELS 7"),
       absl::StatusCode::kInvalidArgument, "channel count"},
      {"duplicate channel", replace(t, "Xrotation Yrotation Zrotation", "Xrotation Xrotation Z"),
       absl::StatusCode::kInvalidArgument, "twice"},
      {"bad offset", replace(t, "OFFSET 0 1 0", "OFFSET 0 one 0"),
       absl::StatusCode::kInvalidArgument, "found 'one'"},
      {"no frames", replace(t, "Frames: 2", "Frames: 0"), absl::StatusCode::kInvalidArgument,
       "no frames"},
      {"absurd frames", replace(t, "Frames: 2", "Frames: 999999999"),
       absl::StatusCode::kResourceExhausted, "cap"},
      {"fractional frames", replace(t, "Frames: 2", "Frames: 1.5"),
       absl::StatusCode::kInvalidArgument, "whole number"},
      {"zero frame time", replace(t, "Frame Time: 0.5", "Frame Time: 0"),
       absl::StatusCode::kInvalidArgument, "frame time"},
      {"too few values", replace(t, "1 2 3 90 0 0 90 0 0", "1 2 3 90 0 0 90 0"),
       absl::StatusCode::kInvalidArgument, "need 18"},
      {"too many values", replace(t, "1 2 3 90 0 0 90 0 0", "1 2 3 90 0 0 90 0 0 4"),
       absl::StatusCode::kInvalidArgument, "does not match"},
      {"NaN value", replace(t, "1 2 3 90", "1 nan 3 90"), absl::StatusCode::kInvalidArgument,
       "not finite"},
      {"infinite value", replace(t, "1 2 3 90", "1 inf 3 90"), absl::StatusCode::kInvalidArgument,
       "not finite"},
      {"garbage value", replace(t, "1 2 3 90", "1 2x 3 90"), absl::StatusCode::kInvalidArgument,
       "'2x'"},
      {"duplicate joint name", replace(t, "JOINT spine", "JOINT hips"),
       absl::StatusCode::kInvalidArgument, "twice"},
      {"unclosed joint", t.substr(0, t.find("}\nMOTION")), absl::StatusCode::kInvalidArgument,
       "ends"},
      {"extra brace", replace(t, "}\nMOTION", "}\n}\nMOTION"), absl::StatusCode::kInvalidArgument,
       "expected MOTION"},
      {"joint without children", replace(t, "    End Site\n    {\n      OFFSET 0 2 0\n    }\n", ""),
       absl::StatusCode::kInvalidArgument, "neither children"},
      {"no MOTION", t.substr(0, t.find("MOTION")), absl::StatusCode::kInvalidArgument, "MOTION"},
  };
  for (const Malformed& c : cases) {
    const auto clip = parse_bvh(c.text);
    ASSERT_FALSE(clip.ok()) << c.what << ": accepted";
    EXPECT_EQ(clip.status().code(), c.code) << c.what << ": " << clip.status();
    EXPECT_NE(std::string(clip.status().message()).find(c.message_part), std::string::npos)
        << c.what << ": message '" << clip.status().message() << "' lacks '" << c.message_part
        << "'";
  }
}

TEST(Bvh, CapsBytesAndJoints) {
  BvhReadSettings small;
  small.max_file_bytes = 100;
  auto clip = parse_bvh(kTiny, small);
  EXPECT_EQ(clip.status().code(), absl::StatusCode::kResourceExhausted) << clip.status();
  BvhReadSettings few;
  few.max_joints = 2;
  clip = parse_bvh(kTiny, few);
  EXPECT_EQ(clip.status().code(), absl::StatusCode::kResourceExhausted) << clip.status();
  EXPECT_TRUE(BvhReadSettings{}.validate().ok()) << "defaults must be valid";
  EXPECT_FALSE(read_bvh("/nonexistent/clip.bvh").ok()) << "a missing file is an error";
}

// Every clip in ../shared/data/mocap, with the joint and frame counts and frame times its
// publishers give for it.
TEST(Bvh, ReadsEveryRealClip) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  struct Expect {
    const char* file;
    int joints, frames;
    double frame_time_s;
    const char* left_hip;
    const char* right_hip;
  };
  const Expect expects[] = {
      {"cmu_01_01.bvh", 31, 2752, 1 / 120.0, "LeftUpLeg", "RightUpLeg"},
      {"cmu_02_02.bvh", 43, 299, 1 / 120.0, "lThigh", "rThigh"},
      {"cmu_12_03.bvh", 31, 566, 1 / 120.0, "LeftUpLeg", "RightUpLeg"},
      {"makehuman_walk1.bvh", 75, 14, 1 / 24.0, "UpLeg_L", "UpLeg_R"},
      {"makehuman_zombieWalk1.bvh", 75, 31, 1 / 24.0, "UpLeg_L", "UpLeg_R"},
      {"makehuman_tpose_default_rig.bvh", 173, 1, 1 / 24.0, "upperleg01.L", "upperleg01.R"},
  };
  for (const Expect& e : expects) {
    const auto clip = read_bvh((data / "mocap" / e.file).string());
    ASSERT_TRUE(clip.ok()) << e.file << ": " << clip.status();
    EXPECT_EQ(real_joint_count(*clip), e.joints) << e.file << ": joint count";
    EXPECT_EQ(clip->frame_count, e.frames) << e.file << ": frame count";
    EXPECT_NEAR(clip->frame_time_s, e.frame_time_s, 1e-4) << e.file << ": frame time";
    EXPECT_EQ(clip->values.size(), static_cast<size_t>(e.frames) * clip->channel_count);
    // Every rig is Y-up with the hips above the feet in its rest pose, left and right apart.
    const BvhFramePose rest = bvh_frame_pose(*clip, -1);
    const int l = clip->find(e.left_hip), r = clip->find(e.right_hip);
    ASSERT_GE(l, 0) << e.file << ": " << e.left_hip;
    ASSERT_GE(r, 0) << e.file << ": " << e.right_hip;
    EXPECT_GT(distance(rest.position[l], rest.position[r]), 0) << e.file << ": hips coincide";
    for (int f : {0, clip->frame_count - 1}) {
      const BvhFramePose p = bvh_frame_pose(*clip, f);
      for (size_t j = 0; j < p.position.size(); ++j) {
        ASSERT_TRUE(is_finite(p.position[j])) << e.file << " frame " << f << " joint " << j;
      }
    }
  }
}

TEST(Bvh, RealClipTruncatedOrCorruptedIsRejected) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  const std::string text = read_file((data / "mocap" / "cmu_12_03.bvh").string()).value_or("");
  ASSERT_FALSE(text.empty());
  auto truncated = parse_bvh(text.substr(0, text.size() - 200));
  EXPECT_FALSE(truncated.ok()) << "a truncated clip must not parse";
  EXPECT_NE(std::string(truncated.status().message()).find("incomplete"), std::string::npos)
      << truncated.status();
  auto lying = parse_bvh(replace(text, "Frames: 566", "Frames: 567"));
  EXPECT_FALSE(lying.ok()) << "a frame count above the rows must not parse";
}

}  // namespace
}  // namespace scanrig
