// Registration on the project's synthetic subjects (synth/synth.h): the true pose comes from
// the synthesiser, the facial landmarks sit on its shaped, detailed clean surface (so the face
// really differs from the template's), and the scan has holes, as a scanner leaves them.
#include <gtest/gtest.h>

#include <optional>

#include "model/kinematics.h"
#include "model/makehuman_import.h"
#include "model/mannequin.h"
#include "register/register.h"
#include "register/register_support.h"
#include "support/test_data.h"
#include "synth/synth.h"

namespace scanrig {
namespace {

std::string message(const Status& s) { return std::string(s.message()); }

const Template* synth_template(const std::string& name) {
  static const Template mannequin = make_mannequin();
  static const std::optional<Template> makehuman = []() -> std::optional<Template> {
    const auto dir = testing::shared_data_dir();
    if (!dir) return std::nullopt;
    auto t = import_makehuman((*dir / "base_model").string());
    if (!t.ok()) return std::nullopt;
    return *std::move(t);
  }();
  if (name == "mannequin") return &mannequin;
  return makehuman ? &*makehuman : nullptr;
}

class SynthRegisterTest : public ::testing::TestWithParam<std::string> {};

// Registration acceptance on 20 seeded synth subjects per template.
TEST_P(SynthRegisterTest, AcceptanceOnSynthSubjects) {
  const Template* tp = synth_template(GetParam());
  if (tp == nullptr) GTEST_SKIP() << "../shared/data is absent: no makehuman template";
  const Template& t = *tp;
  std::vector<double> angles;
  double worst_rms = 0, worst_facial = 0, sq3d = 0, sq_axis = 0;
  int n = 0;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    SynthSettings ss;
    ss.seed = seed;
    ss.target_triangles = 10'000;
    ss.detail_amplitude_mm = 2.0;
    ss.landmark_noise_mm = 5.0;  // sigma per axis
    const auto subject = make_subject(t, ss);
    ASSERT_TRUE(subject.ok()) << message(subject.status());
    testing::Subject truth;
    truth.truth = subject->pose;
    const auto r = register_to_landmarks(t, subject->landmarks);
    ASSERT_TRUE(r.ok()) << "seed " << seed << ": " << message(r.status());
    const auto acc = testing::measure(t, truth, *r);
    worst_rms = std::max(worst_rms, acc.joint_landmark_rms_mm);
    worst_facial = std::max(worst_facial, acc.facial_max_mm);
    angles.insert(angles.end(), acc.joint_angle_errors_deg.begin(),
                  acc.joint_angle_errors_deg.end());
    EXPECT_LE(acc.joint_landmark_rms_mm, 1.0) << "seed " << seed << " joint-landmark RMS";
    EXPECT_LE(acc.facial_max_mm, 0.1) << "seed " << seed << " facial landmarks after the warp";

    // Noise: synth's sigma is per axis; the 3D-RMS-5-mm case scales its noise by 1/sqrt(3).
    const auto rn = register_to_landmarks(t, subject->noisy_landmarks);
    ASSERT_TRUE(rn.ok()) << "seed " << seed << " noisy: " << message(rn.status());
    const double e_axis = testing::measure(t, truth, *rn).joint_position_rms_mm;
    LandmarkSet scaled = subject->landmarks;
    for (auto& [name, p] : scaled.points) {
      p += (subject->noisy_landmarks.points.at(name) - p) / std::sqrt(3.0);
    }
    const auto r3 = register_to_landmarks(t, scaled);
    ASSERT_TRUE(r3.ok()) << "seed " << seed << " noisy/sqrt(3): " << message(r3.status());
    const double e3d = testing::measure(t, truth, *r3).joint_position_rms_mm;
    sq_axis += e_axis * e_axis;
    sq3d += e3d * e3d;
    ++n;
  }
  const double med = testing::median(angles);
  const double rms3d = std::sqrt(sq3d / n), rms_axis = std::sqrt(sq_axis / n);
  EXPECT_LE(med, 1.0) << "median joint-angle error";
  EXPECT_LE(rms3d, 6.0) << "joint-position RMS, 5 mm 3D-RMS landmark noise";
  EXPECT_LE(rms_axis, 7.5) << "joint-position RMS, sigma 5 mm per axis (floor ~7.1 mm)";
  std::printf(
      "[synth %s] exact: worst joint RMS %.4f mm, median angle %.4f deg, worst facial "
      "%.5f mm; noise 5 mm 3D RMS: %.3f mm; sigma 5 mm/axis: %.3f mm\n",
      GetParam().c_str(), worst_rms, med, worst_facial, rms3d, rms_axis);
}

INSTANTIATE_TEST_SUITE_P(Templates, SynthRegisterTest, ::testing::Values("mannequin", "makehuman"));

// Ray landmarks against a synth scan with holes (under the arms, soles, head top).
TEST(SynthRegisterTest, RaysOnAScanWithHoles) {
  const Template& t = *synth_template("mannequin");
  SynthSettings ss;
  ss.seed = 4;
  ss.target_triangles = 40'000;
  ss.pose_fraction = 0.15;
  ss.max_root_yaw_deg = 0;
  ss.hole_fraction = 0.03;
  const auto subject = make_subject(t, ss);
  ASSERT_TRUE(subject.ok()) << message(subject.status());
  LandmarkSet set = subject->landmarks;
  for (const char* name : {"l_knee", "r_knee"}) {
    const Vec3 p = set.points.at(name);
    set.points.erase(name);
    set.rays[name] = {p + Vec3{0, 0, 2}, {0, 0, -1}};
  }
  const auto r = register_to_landmarks(t, set, {.mesh = &subject->scan});
  ASSERT_TRUE(r.ok()) << message(r.status());
  for (const LandmarkResidual& lr : r->report.landmarks) {
    if (!lr.from_ray) continue;
    const double err = distance(lr.target, subject->landmarks.points.at(lr.name));
    EXPECT_LT(err, 0.03) << lr.name << " resolved " << err * 1000 << " mm from the joint";
  }
  EXPECT_LT(r->report.joint_rms_mm, 15.0) << "registration from two ray knees";
}

}  // namespace
}  // namespace scanrig
