#include "model/landmarks.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <set>

namespace scanrig {
namespace {

std::string message(const Status& s) { return std::string(s.message()); }

// Parses `json` and expects a failure whose message contains `needle`.
void expect_error(const std::string& json, const std::string& needle,
                  absl::StatusCode code = absl::StatusCode::kInvalidArgument,
                  const LandmarkLimits& limits = {}) {
  const auto r = parse_landmarks_json(json, limits);
  ASSERT_FALSE(r.ok()) << "accepted bad landmark file: " << json;
  EXPECT_EQ(r.status().code(), code) << message(r.status());
  EXPECT_NE(message(r.status()).find(needle), std::string::npos)
      << "message \"" << message(r.status()) << "\" does not mention \"" << needle << "\"";
}

TEST(LandmarksTest, VocabularyCoversTheIssue) {
  std::set<std::string> names;
  int required = 0;
  for (const LandmarkInfo& info : landmark_vocabulary()) {
    EXPECT_TRUE(names.insert(std::string(info.name)).second) << "repeated name " << info.name;
    EXPECT_FALSE(info.description.empty()) << info.name << " has no description";
    required += info.required ? 1 : 0;
  }
  EXPECT_EQ(required, 12) << "exactly the 12 limb joints are required";
  for (const char* name : {"l_hip",
                           "r_hip",
                           "l_knee",
                           "r_knee",
                           "l_ankle",
                           "r_ankle",
                           "l_shoulder",
                           "r_shoulder",
                           "l_elbow",
                           "r_elbow",
                           "l_wrist",
                           "r_wrist",
                           "l_sternoclavicular",
                           "r_sternoclavicular",
                           "vl1",
                           "skullbase",
                           "head_top",
                           "l_hand_tip",
                           "r_hand_tip",
                           "l_toe_tip",
                           "r_toe_tip",
                           "fdp_2.1",
                           "fdp_9.3",
                           "fdp_3.5",
                           "fdp_3.6",
                           "fdp_8.3",
                           "fdp_8.4"}) {
    EXPECT_TRUE(find_landmark(name).has_value()) << "vocabulary lacks " << name;
  }
  EXPECT_EQ(find_landmark("l_elbow")->kind, LandmarkKind::kJoint) << "joint kind";
  EXPECT_EQ(find_landmark("head_top")->kind, LandmarkKind::kExtremity) << "extremity kind";
  EXPECT_EQ(find_landmark("fdp_9.3")->kind, LandmarkKind::kFacial) << "facial kind";
  EXPECT_FALSE(find_landmark("l_elbw").has_value()) << "typo must not be found";
}

TEST(LandmarksTest, ParsesUnitsPointsAndRays) {
  const auto r = parse_landmarks_json(R"({
    "units": "mm",
    "points": {"l_elbow": [100, 1200, -5.5], "fdp_9.3": [0, 1650, 100]},
    "rays": {"r_knee": {"origin": [0, 500, 2000], "direction": [0, 0, -10]}}
  })");
  ASSERT_TRUE(r.ok()) << message(r.status());
  EXPECT_NEAR(r->points.at("l_elbow").x, 0.1, 1e-15) << "mm converted to metres";
  EXPECT_NEAR(r->points.at("l_elbow").z, -0.0055, 1e-15) << "mm converted to metres";
  EXPECT_NEAR(r->rays.at("r_knee").origin.z, 2.0, 1e-15) << "ray origin in metres";
  EXPECT_EQ(r->rays.at("r_knee").direction, (Vec3{0, 0, -1})) << "ray direction normalised";

  const auto cm = parse_landmarks_json(R"({"units": "cm", "points": {"vl1": [1, 2, 3]}})");
  ASSERT_TRUE(cm.ok()) << message(cm.status());
  EXPECT_NEAR(cm->points.at("vl1").y, 0.02, 1e-15) << "cm converted to metres";
}

TEST(LandmarksTest, RoundTripThroughJsonAndFile) {
  LandmarkSet set;
  set.points["l_wrist"] = {0.123456789012345, -1.5, 2e-7};
  set.points["fdp_3.5"] = {0.03, 1.6, 0.1};
  set.rays["head_top"] = {{0.1, 2.5, 3.0}, normalized(Vec3{0.2, -1, -0.3})};
  const auto back = parse_landmarks_json(landmarks_to_json(set));
  ASSERT_TRUE(back.ok()) << message(back.status());
  EXPECT_EQ(back->points, set.points) << "points must round-trip bit-exactly";
  ASSERT_EQ(back->rays.size(), 1u) << "ray kept";
  EXPECT_EQ(back->rays.at("head_top").origin, set.rays.at("head_top").origin) << "ray origin";
  EXPECT_LT(distance(back->rays.at("head_top").direction, set.rays.at("head_top").direction), 1e-15)
      << "ray direction";

  const std::string path =
      (std::filesystem::temp_directory_path() / "scanrig_landmarks_test.json").string();
  ASSERT_TRUE(write_landmarks_file(path, set).ok()) << "write";
  const auto read = read_landmarks_file(path);
  ASSERT_TRUE(read.ok()) << message(read.status());
  EXPECT_EQ(read->points, set.points) << "file round trip";
  std::filesystem::remove(path);
  const auto missing = read_landmarks_file(path);
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound) << message(missing.status());
}

TEST(LandmarksTest, RejectsEveryBadCase) {
  expect_error("{", "not valid JSON");
  expect_error("[1, 2]", "must be a JSON object");
  expect_error(R"({"points": {"vl1": [1, 2, 3]}})", "no \"units\"");
  expect_error(R"({"units": "inch", "points": {"vl1": [1, 2, 3]}})", "\"inch\"");
  expect_error(R"({"units": 1, "points": {}})", "must be a string");
  expect_error(R"({"units": "m"})", "no points and no rays");
  expect_error(R"({"units": "m", "pionts": {}})", "unknown key \"pionts\"");
  expect_error(R"({"units": "m", "points": {"l_elbw": [1, 2, 3]}})", "unknown landmark \"l_elbw\"");
  expect_error(R"({"units": "m", "points": {"vl1": [1, "2", 3]}})", "landmark vl1 value 1");
  expect_error(R"({"units": "m", "points": {"vl1": [1, true, 3]}})", "not a number");
  expect_error(R"({"units": "m", "points": {"vl1": [1, 2]}})", "has 2 values");
  expect_error(R"({"units": "m", "points": {"vl1": [1, 2, 3, 4]}})", "has 4 values");
  expect_error(R"({"units": "m", "points": {"vl1": {"x": 1}}})", "must be an array");
  expect_error(R"({"units": "m", "points": {"vl1": [1, 2, NaN]}})", "not valid JSON");
  expect_error(R"({"units": "m", "points": {"vl1": [1, 2, 1e999]}})", "");
  expect_error(R"({"units": "m", "points": {"vl1": [1, 2, 3], "vl1": [1, 2, 4]}})",
               "\"vl1\" twice");
  expect_error(R"({"units": "m", "units": "mm", "points": {"vl1": [1, 2, 3]}})", "\"units\" twice");
  expect_error(R"({"units": "m", "points": {"vl1": [1, 2, 3]},
                   "rays": {"vl1": {"origin": [0, 0, 0], "direction": [0, 0, 1]}}})",
               "both as a point and as a ray");
  expect_error(R"({"units": "m", "rays": {"vl1": {"origin": [0, 0, 0], "direction": [0, 0, 0]}}})",
               "zero");
  expect_error(R"({"units": "m", "rays": {"vl1": {"origin": [0, 0, 0]}}})", "no direction");
  expect_error(R"({"units": "m", "rays": {"vl1": {"direction": [0, 0, 1]}}})", "no origin");
  expect_error(R"({"units": "m", "rays": {"vl1": {"origin": [0, 0, 0], "direction": [0, 0, 1],
                   "origin": [1, 1, 1]}}})",
               "\"origin\" twice");
  expect_error(R"({"units": "m", "points": {"vl1": [1, 2, 5000]}})", "beyond the limit");
  expect_error(R"({"units": "mm", "points": {"vl1": [1, 2, 5e6]}})", "beyond the limit");

  LandmarkLimits few;
  few.max_landmarks = 2;
  expect_error(R"({"units": "m", "points": {"vl1": [1, 2, 3], "l_hip": [1, 2, 3],
                   "r_hip": [1, 2, 3]}})",
               "limit of 2 landmarks", absl::StatusCode::kResourceExhausted, few);
  LandmarkLimits small;
  small.max_bytes = 10;
  expect_error(R"({"units": "m", "points": {"vl1": [1, 2, 3]}})", "bytes",
               absl::StatusCode::kResourceExhausted, small);
}

}  // namespace
}  // namespace scanrig
