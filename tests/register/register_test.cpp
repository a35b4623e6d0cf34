#include "register/register.h"

#include <gtest/gtest.h>

#include <optional>

#include "model/kinematics.h"
#include "model/makehuman_import.h"
#include "model/mannequin.h"
#include "register/register_support.h"
#include "support/test_data.h"

namespace scanrig {
namespace {

using testing::make_fixture_template;
using testing::make_subject;
using testing::median;

std::string message(const Status& s) { return std::string(s.message()); }

const Template& fixture() {
  static const Template t = make_fixture_template();
  return t;
}

const Template& mannequin() {
  static const Template t = make_mannequin();
  return t;
}

// The makehuman template, imported once from ../shared/data/base_model; null where absent.
const Template* makehuman() {
  static const std::optional<Template> t = []() -> std::optional<Template> {
    const auto dir = testing::shared_data_dir();
    if (!dir) return std::nullopt;
    auto imported = import_makehuman((*dir / "base_model").string());
    if (!imported.ok()) {
      ADD_FAILURE() << "makehuman import failed: " << message(imported.status());
      return std::nullopt;
    }
    return *std::move(imported);
  }();
  return t ? &*t : nullptr;
}

const Template* template_named(const std::string& name) {
  if (name == "makehuman") return makehuman();
  return name == "mannequin" ? &mannequin() : &fixture();
}

#define TEMPLATE_OR_SKIP(t)                                                                  \
  const Template* t##_ptr = template_named(GetParam());                                      \
  if (t##_ptr == nullptr) GTEST_SKIP() << "../shared/data is absent: no makehuman template"; \
  const Template& t = *t##_ptr

TEST(RegisterSettingsTest, DefaultsAreValid) {
  const RegisterSettings s;
  EXPECT_TRUE(s.validate().ok()) << message(s.validate());
  RegisterSettings bad;
  bad.voxel_size_m = 0;
  EXPECT_FALSE(bad.validate().ok()) << "zero voxel size accepted";
  bad = {};
  bad.max_iterations = 0;
  EXPECT_NE(message(bad.validate()).find("max_iterations"), std::string::npos)
      << message(bad.validate());
}

class RegisterAcceptanceTest : public ::testing::TestWithParam<std::string> {};

// Acceptance: exact landmarks -> joint-landmark RMS <= 1 mm and median joint-angle
// error <= 1 degree; facial landmarks within 0.1 mm after the warp.
TEST_P(RegisterAcceptanceTest, ExactLandmarksRecoverThePose) {
  TEMPLATE_OR_SKIP(t);
  std::vector<double> angles;
  double worst_rms = 0, worst_facial = 0;
  for (uint32_t seed = 1; seed <= 20; ++seed) {
    const auto subject = make_subject(t, seed);
    const auto r = register_to_landmarks(t, subject.landmarks);
    ASSERT_TRUE(r.ok()) << "seed " << seed << ": " << message(r.status());
    const auto acc = testing::measure(t, subject, *r);
    worst_rms = std::max(worst_rms, acc.joint_landmark_rms_mm);
    worst_facial = std::max(worst_facial, acc.facial_max_mm);
    angles.insert(angles.end(), acc.joint_angle_errors_deg.begin(),
                  acc.joint_angle_errors_deg.end());
    EXPECT_LE(acc.joint_landmark_rms_mm, 1.0) << "seed " << seed << " joint-landmark RMS";
    EXPECT_LE(acc.facial_max_mm, 0.1) << "seed " << seed << " facial landmark after warp";
    EXPECT_TRUE(check_pose_in_bounds(t.skeleton, r->pose).ok())
        << "seed " << seed << ": " << message(check_pose_in_bounds(t.skeleton, r->pose));
  }
  const double med = median(angles);
  EXPECT_LE(med, 1.0) << "median joint-angle error over 20 subjects";
  std::printf(
      "[%s] exact: worst joint-landmark RMS %.4f mm, median joint-angle error %.4f deg, "
      "worst facial after warp %.5f mm\n",
      GetParam().c_str(), worst_rms, med, worst_facial);
}

// Acceptance: landmarks with 5 mm Gaussian noise -> joint-position RMS <= 6 mm. "5 mm"
// is read as the RMS length of the 3D noise vector (sigma = 5/sqrt(3) mm per axis). With
// sigma = 5 mm per axis (8.7 mm 3D) no estimator can reach 6 mm: a limb joint keeps two free
// directions (the sphere about its parent joint), so its error cannot drop below about
// sigma * sqrt(2) = 7.1 mm; that case is checked against 7.5 mm.
double noisy_joint_rms_mm(const Template& t, double sigma_per_axis_m) {
  double sq = 0;
  int n = 0;
  for (uint32_t seed = 101; seed <= 120; ++seed) {
    const auto subject = make_subject(t, seed, sigma_per_axis_m);
    const auto r = register_to_landmarks(t, subject.landmarks);
    EXPECT_TRUE(r.ok()) << "seed " << seed << ": " << message(r.status());
    if (!r.ok()) continue;
    const auto acc = testing::measure(t, subject, *r);
    sq += acc.joint_position_rms_mm * acc.joint_position_rms_mm;
    ++n;
  }
  return n > 0 ? std::sqrt(sq / n) : 1e9;
}

TEST_P(RegisterAcceptanceTest, NoisyLandmarksKeepJointsClose) {
  TEMPLATE_OR_SKIP(t);
  const double rms3d = noisy_joint_rms_mm(t, 0.005 / std::sqrt(3.0));
  EXPECT_LE(rms3d, 6.0) << "joint-position RMS with 5 mm (3D RMS) landmark noise";
  const double rms_axis = noisy_joint_rms_mm(t, 0.005);
  EXPECT_LE(rms_axis, 7.5) << "joint-position RMS with sigma = 5 mm per axis";
  std::printf(
      "[%s] noise 5 mm 3D RMS: joint-position RMS %.3f mm; sigma 5 mm per axis: %.3f mm "
      "(20 subjects each)\n",
      GetParam().c_str(), rms3d, rms_axis);
}

INSTANTIATE_TEST_SUITE_P(Templates, RegisterAcceptanceTest,
                         ::testing::Values("fixture", "mannequin", "makehuman"));

TEST(RegisterTest, WarpStaysOnTheHead) {
  const Template& t = fixture();
  const auto subject = make_subject(t, 7, 0.0, 0.008);
  const auto r = register_to_landmarks(t, subject.landmarks);
  ASSERT_TRUE(r.ok()) << message(r.status());
  EXPECT_GT(r->report.facial_rms_before_warp_mm, 1.0) << "the warp had work to do";
  EXPECT_LE(r->report.facial_max_after_warp_mm, 0.1) << "facial landmarks matched";
  EXPECT_GT(r->report.warp_anchor_count, 0) << "zero-offset anchors were placed";
  const TriangleMesh unwarped = pose_mesh(t.skeleton, t.mesh, r->pose);
  int moved_off_head = 0, moved_on_head = 0;
  for (int i = 0; i < t.mesh.vertex_count(); ++i) {
    double head = 0;
    for (int k = 0; k < 4; ++k)
      head += t.mesh.skin[i].bone[k] == kSkullbase ? t.mesh.skin[i].weight[k] : 0;
    const double d = distance(unwarped.positions[i], r->mesh.positions[i]);
    if (head == 0 && d > 0) ++moved_off_head;
    if (head > 0 && d > 1e-4) ++moved_on_head;
  }
  EXPECT_EQ(moved_off_head, 0) << "the facial warp moved vertices that are not on the head";
  EXPECT_GT(moved_on_head, 0) << "the facial warp moved nothing";
}

TEST(RegisterTest, MissingOptionalLandmarksDropOut) {
  const Template& t = mannequin();
  auto subject = make_subject(t, 33);
  LandmarkSet only_required;
  for (const LandmarkInfo& info : landmark_vocabulary()) {
    if (info.required) {
      only_required.points[std::string(info.name)] =
          subject.landmarks.points.at(std::string(info.name));
    }
  }
  const auto r = register_to_landmarks(t, only_required);
  ASSERT_TRUE(r.ok()) << message(r.status());
  EXPECT_LE(r->report.joint_rms_mm, 1.0) << "the 12 limb joints alone are fitted";
  EXPECT_EQ(r->report.landmarks.size(), 12u) << "only the given landmarks are reported";
}

// Statues hide knees under drapery (../shared/data/scans_fullbody: zenobia's l_knee): a hidden
// elbow or knee is estimated from its limb's ends and the mirror side's segment lengths.
TEST(RegisterTest, HiddenKneeIsEstimatedFromItsLimbAndTheMirrorSide) {
  const Template& t = mannequin();
  for (uint32_t seed : {3u, 8u, 21u}) {
    auto subject = make_subject(t, seed);
    LandmarkSet s = subject.landmarks;
    const Vec3 true_knee = s.points.at("l_knee");
    s.points.erase("l_knee");
    const auto r = register_to_landmarks(t, s);
    ASSERT_TRUE(r.ok()) << "seed " << seed << ": " << message(r.status());
    ASSERT_EQ(r->report.estimated_joints.size(), 1u) << "the hidden knee is reported";
    EXPECT_EQ(r->report.estimated_joints[0], "l_knee");
    EXPECT_LE(r->report.joint_rms_mm, 2.0) << "seed " << seed << ": the other joints still fit";
    const SkeletonState st = forward_kinematics(t.skeleton, r->pose);
    const double knee_error_mm = 1e3 * distance(st.joint_world[kLKnee].translation, true_knee);
    EXPECT_LE(knee_error_mm, 60.0) << "seed " << seed << ": the estimated knee is " << knee_error_mm
                                   << " mm from the true one";
    EXPECT_NEAR(r->pose.lengths_m[kThigh], subject.truth.lengths_m[kThigh], 2e-3)
        << "seed " << seed << ": the thigh length comes from the mirror side";
  }
}

TEST(RegisterTest, BadInputGivesClearErrors) {
  const Template& t = fixture();
  const auto subject = make_subject(t, 5);
  auto expect_error = [&](LandmarkSet set, const std::string& needle, const char* what) {
    const auto r = register_to_landmarks(t, set);
    ASSERT_FALSE(r.ok()) << what << ": accepted";
    EXPECT_NE(message(r.status()).find(needle), std::string::npos)
        << what << ": message \"" << message(r.status()) << "\" lacks \"" << needle << "\"";
  };
  {
    LandmarkSet s = subject.landmarks;
    s.points.erase("l_wrist");
    s.points.erase("r_knee");
    s.points.erase("l_knee");  // with its mirror gone too, a knee cannot be estimated
    expect_error(s, "missing required landmarks: ", "missing");
    expect_error(s, "l_wrist", "missing wrist named");
    expect_error(s, "r_knee", "missing knee named");
  }
  {
    LandmarkSet s = subject.landmarks;
    s.points.erase("l_hip");
    s.points.erase("r_knee");  // its limb lacks a hip: not recoverable
    expect_error(s, "missing required landmarks: ", "missing hip and knee");
  }
  {
    LandmarkSet s = subject.landmarks;
    s.points["l_wristt"] = {0, 0, 0};
    expect_error(s, "unknown landmark \"l_wristt\"", "unknown name");
  }
  {
    LandmarkSet s = subject.landmarks;
    s.points["l_elbow"].y = std::nan("");
    expect_error(s, "l_elbow has a non-finite", "NaN");
  }
  {
    LandmarkSet s = subject.landmarks;
    s.points["l_elbow"].x = INFINITY;
    expect_error(s, "l_elbow has a non-finite", "infinity");
  }
  {
    LandmarkSet s = subject.landmarks;
    s.rays["l_elbow"] = {{0, 0, 0}, {0, 0, 1}};
    expect_error(s, "both as a point and as a ray", "duplicate");
  }
  {
    LandmarkSet s = subject.landmarks;
    s.points["l_wrist"] = s.points["l_elbow"];
    expect_error(s, "landmarks l_elbow and l_wrist are 0 mm apart", "degenerate");
  }
  {
    // A giant: everything three times too far from the pelvis.
    LandmarkSet s = subject.landmarks;
    const Vec3 c = s.points["l_hip"];
    for (auto& [name, p] : s.points) p = c + 3.0 * (p - c);
    expect_error(s, "above its upper bound", "proportions");
  }
  {
    // Sides swapped on the arms only: the fit cannot explain it.
    LandmarkSet s = subject.landmarks;
    std::swap(s.points["l_wrist"], s.points["r_wrist"]);
    std::swap(s.points["l_elbow"], s.points["r_elbow"]);
    expect_error(s, "do not fit", "swapped arms");
  }
  {
    LandmarkSet s = subject.landmarks;
    s.rays["fdp_11.1"] = {{0, 0, 0}, {0, 0, 1}};
    s.points.erase("fdp_11.1");
    const auto r = register_to_landmarks(t, s);
    EXPECT_EQ(r.status().code(), absl::StatusCode::kFailedPrecondition)
        << "a ray without a scan: " << message(r.status());
  }
}

TEST(RegisterTest, UnitsOrientationAndSizeComeFromTheFile) {
  // The same subject in millimetres through the file reader gives the same pose.
  const Template& t = fixture();
  const auto subject = make_subject(t, 9);
  LandmarkSet mm;
  std::string json = "{\"units\": \"mm\", \"points\": {";
  bool first = true;
  for (const auto& [name, p] : subject.landmarks.points) {
    json += (first ? "" : ", ") + ("\"" + name + "\": [") + std::to_string(p.x * 1000) + ", " +
            std::to_string(p.y * 1000) + ", " + std::to_string(p.z * 1000) + "]";
    first = false;
  }
  json += "}}";
  const auto parsed = parse_landmarks_json(json);
  ASSERT_TRUE(parsed.ok()) << message(parsed.status());
  const auto a = register_to_landmarks(t, subject.landmarks);
  const auto b = register_to_landmarks(t, *parsed);
  ASSERT_TRUE(a.ok() && b.ok()) << "both register";
  const auto sa = forward_kinematics(t.skeleton, a->pose),
             sb = forward_kinematics(t.skeleton, b->pose);
  for (int j = 0; j < kJointCount; ++j) {
    EXPECT_LT(distance(sa.joint_world[j].translation, sb.joint_world[j].translation), 1e-4)
        << "joint " << joint_name(j) << " differs between m and mm input";
  }
}

}  // namespace
}  // namespace scanrig
