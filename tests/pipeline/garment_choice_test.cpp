// The garment decision on hand-made residual layers over the mannequin's skeleton: which
// patches count as cloth between the legs, where their hem is, and when the variant is kept.
#include "pipeline/garment_choice.h"

#include <gtest/gtest.h>

#include "model/mannequin.h"
#include "pipeline/settings.h"

namespace scanrig {
namespace {

// A strip of `rows` x 2 vertices at x in {-0.02, 0.02}, z = 0.12 (in front of the legs), from
// y_top down to y_bottom, as one patch following `bones`.
void add_strip(ResidualLayer* layer, double y_top, double y_bottom, int rows,
               std::vector<int32_t> bones, double area_fraction) {
  const int32_t patch = static_cast<int32_t>(layer->report.patches.size());
  const int32_t base = layer->mesh.vertex_count();
  for (int r = 0; r < rows; ++r) {
    const double y = y_top + (y_bottom - y_top) * r / (rows - 1);
    for (const double x : {-0.02, 0.02}) {
      layer->mesh.positions.push_back({x, y, 0.12});
      layer->vertex_patch.push_back(patch);
    }
  }
  for (int r = 0; r + 1 < rows; ++r) {
    const int32_t a = base + 2 * r;
    layer->mesh.faces.push_back({a, a + 2, a + 1});
    layer->mesh.faces.push_back({a + 1, a + 2, a + 3});
  }
  ResidualPatch p;
  p.triangles = 2 * (rows - 1);
  p.area_fraction = area_fraction;
  p.bones = std::move(bones);
  layer->report.patches.push_back(p);
  layer->report.area_fraction += area_fraction;
}

TEST(GarmentChoice, ClothBetweenTheLegsIndicatesTheRobeWithItsHem) {
  const Template body = make_mannequin();
  const Pose rest = Pose::rest(body.skeleton);
  const GarmentChoiceSettings settings;
  ASSERT_TRUE(settings.validate().ok());

  ResidualLayer layer;
  // From the hips to the knees (y 0.495 at rest), following both thighs: a skirt's front.
  add_strip(&layer, 0.85, body.skeleton.joints[kLKnee].rest_position.y, 41, {kLHip, kRHip}, 0.06);
  // A patch on one leg only (a fold) does not bridge the legs.
  add_strip(&layer, 0.3, 0.1, 5, {kLKnee, kLAnkle}, 0.03);
  const GarmentEvidence e = measure_garment_evidence(body.skeleton, rest, layer, settings);
  EXPECT_EQ(e.leg_bridge_patches, 1);
  EXPECT_DOUBLE_EQ(e.leg_bridge_area_fraction, 0.06) << "only the bridging patch counts";
  EXPECT_TRUE(e.robe_indicated) << e.reason;
  EXPECT_NEAR(e.hem_leg_position, 1.0, 0.05) << "the strip ends at the knees";
  EXPECT_NEAR(e.hem_rest_height_m, body.skeleton.joints[kLKnee].rest_position.y, 0.02);
  EXPECT_NE(e.reason.find("threshold 2 %"), std::string::npos) << e.reason;

  GarmentChoiceSettings off = settings;
  off.enabled = false;
  EXPECT_FALSE(measure_garment_evidence(body.skeleton, rest, layer, off).robe_indicated);
  GarmentChoiceSettings strict = settings;
  strict.min_leg_bridge_area_fraction = 0.1;
  EXPECT_FALSE(measure_garment_evidence(body.skeleton, rest, layer, strict).robe_indicated)
      << "6 % is below a 10 % threshold";
  EXPECT_FALSE(
      measure_garment_evidence(body.skeleton, rest, ResidualLayer{}, settings).robe_indicated)
      << "nothing unmapped, no robe";
}

TEST(GarmentChoice, TheVariantIsKeptOnlyIfItsResidualLayerIsSmallerAndItFits) {
  const GarmentChoiceSettings s;  // residual at most 0.8 of the body's, fit at most 1.4x
  const ControlMeasures body{0.25, 0.005};
  EXPECT_TRUE(choose_garment_variant(body, {0.01, 0.004}, s).use_variant);
  EXPECT_FALSE(choose_garment_variant(body, {0.22, 0.004}, s).use_variant);
  GarmentChoiceSettings half = s;
  half.max_residual_ratio = 0.5;
  EXPECT_FALSE(choose_garment_variant(body, {0.15, 0.004}, half).use_variant)
      << "0.6 of it is too much";
  EXPECT_NE(choose_garment_variant(body, {0.22, 0.004}, s).reason.find("22 %"), std::string::npos);
  // A smaller residual layer does not make up for a surface the fit left off the scan.
  const GarmentChoice off = choose_garment_variant(body, {0.01, 0.008}, s);
  EXPECT_FALSE(off.use_variant);
  EXPECT_NE(off.reason.find("fit RMS 8 mm against 5 mm"), std::string::npos) << off.reason;
  EXPECT_TRUE(choose_garment_variant(body, {0.01, 0.0069}, s).use_variant) << "1.38x fits";
}

TEST(GarmentChoice, TheRobeIsRegisteredWithTheKneesItCoversOnTheHipAnkleLines) {
  const Template body = make_mannequin();
  const Skeleton& s = body.skeleton;
  LandmarkSet landmarks;
  landmarks.points["l_hip"] = {0.1, 0.9, 0.0};
  landmarks.points["l_ankle"] = {0.1, 0.1, -0.02};
  landmarks.points["l_knee"] = {0.1, 0.5, 0.08};  // on the cloth, 8 cm in front
  landmarks.points["r_hip"] = {-0.1, 0.9, 0.0};
  landmarks.points["r_ankle"] = {-0.1, 0.1, 0.0};
  landmarks.rays["r_knee"] = {{-0.1, 0.5, 1.0}, {0, 0, -1}};  // a ray is kept as it is
  GarmentEvidence e;
  e.hem_leg_position = 2.2;  // below the ankles: the knees are covered
  const GarmentChoiceSettings settings;
  std::vector<std::string> moved;
  const LandmarkSet out = robe_landmarks(landmarks, s, e, settings, &moved);
  ASSERT_EQ(moved, std::vector<std::string>{"l_knee"});
  const double thigh = distance(s.joints[kLHip].rest_position, s.joints[kLKnee].rest_position);
  const double shank = distance(s.joints[kLKnee].rest_position, s.joints[kLAnkle].rest_position);
  const double t = thigh / (thigh + shank);
  const Vec3 knee = out.points.at("l_knee");
  EXPECT_NEAR(knee.y, 0.9 - 0.8 * t, 1e-12);
  EXPECT_NEAR(knee.z, -0.02 * t, 1e-12) << "on the hip-ankle line, not on the cloth";
  EXPECT_EQ(out.rays.count("r_knee"), 1u);
  EXPECT_EQ(out.points.at("l_hip").x, 0.1) << "the other landmarks are the scan's";

  GarmentEvidence skirt = e;
  skirt.hem_leg_position = 0.8;  // above the knees: they are seen
  EXPECT_EQ(robe_landmarks(landmarks, s, skirt, settings).points.at("l_knee").z, 0.08);
  GarmentChoiceSettings off = settings;
  off.straighten_covered_knees = false;
  EXPECT_EQ(robe_landmarks(landmarks, s, e, off).points.at("l_knee").z, 0.08);
}

TEST(GarmentChoice, SettingsAreValidatedAndOverridable) {
  PipelineSettings p;
  ASSERT_TRUE(apply_settings_json(
                  R"({"garment": {"min_leg_bridge_area_fraction": 0.05, "enabled": false}})", &p)
                  .ok());
  EXPECT_EQ(p.garment.min_leg_bridge_area_fraction, 0.05);
  EXPECT_FALSE(p.garment.enabled);
  for (const char* bad :
       {R"({"garment": {"hem_quantile": 0.2}})", R"({"garment": {"max_residual_ratio": 0}})",
        R"({"garment": {"min_leg_bridge_area_fraction": 2}})",
        R"({"garment": {"max_fit_distance_ratio": 0}})"}) {
    const Status s = apply_settings_json(bad, &p);
    EXPECT_FALSE(s.ok()) << bad;
    EXPECT_NE(std::string(s.message()).find("garment settings"), std::string::npos) << s;
  }
}

}  // namespace
}  // namespace scanrig
