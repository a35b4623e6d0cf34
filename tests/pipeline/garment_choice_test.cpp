// The garment decision on hand-made residual layers over the mannequin's skeleton: which
// patches count as cloth between the legs, where their hem is, and when the variant is kept.
#include "pipeline/garment_choice.h"

#include <gtest/gtest.h>

#include "model/mannequin.h"
#include "pipeline/settings.h"

namespace scanrig {
namespace {

// The report's entry for the patch just added to `layer`.
void add_patch_report(ResidualLayer* layer, int64_t triangles, std::vector<int32_t> bones,
                      double area_fraction) {
  ResidualPatch p;
  p.triangles = triangles;
  p.area_fraction = area_fraction;
  p.bones = std::move(bones);
  layer->report.patches.push_back(p);
  layer->report.area_fraction += area_fraction;
}

// A strip of `rows` x 2 vertices at x in {-0.02, 0.02}, z = 0.12 (in front of the legs), from
// y_top down to y_bottom, as one patch following `bones` (its vertices skinned to the first).
void add_strip(ResidualLayer* layer, double y_top, double y_bottom, int rows,
               std::vector<int32_t> bones, double area_fraction) {
  const int32_t patch = static_cast<int32_t>(layer->report.patches.size());
  const int32_t base = layer->mesh.vertex_count();
  for (int r = 0; r < rows; ++r) {
    const double y = y_top + (y_bottom - y_top) * r / (rows - 1);
    for (const double x : {-0.02, 0.02}) {
      layer->mesh.positions.push_back({x, y, 0.12});
      layer->vertex_patch.push_back(patch);
      SkinInfluences w;
      w.bone[0] = bones.front();
      w.weight[0] = 1;
      layer->mesh.skin.push_back(w);
    }
  }
  for (int r = 0; r + 1 < rows; ++r) {
    const int32_t a = base + 2 * r;
    layer->mesh.faces.push_back({a, a + 2, a + 1});
    layer->mesh.faces.push_back({a + 1, a + 2, a + 3});
  }
  add_patch_report(layer, 2 * (rows - 1), std::move(bones), area_fraction);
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

// `count` vertices along the rest pose's left arm from the shoulder to `reach` (1 elbow, 2
// wrist), 6 cm in front of it, each skinned to the arm's bone there, then `torso_vertices` on
// the chest skinned to vl1: one patch spanning the left arm and the torso (a cape over the arm).
void add_arm_bridge(ResidualLayer* layer, const Skeleton& s, double reach, int count,
                    int torso_vertices, double area_fraction) {
  const int32_t patch = static_cast<int32_t>(layer->report.patches.size());
  const int32_t base = layer->mesh.vertex_count();
  const Vec3 shoulder = s.joints[kLShoulder].rest_position;
  const Vec3 elbow = s.joints[kLElbow].rest_position;
  const Vec3 wrist = s.joints[kLWrist].rest_position;
  const auto add = [&](Vec3 p, int bone) {
    layer->mesh.positions.push_back(p);
    SkinInfluences w;
    w.bone[0] = bone;
    w.weight[0] = 1;
    layer->mesh.skin.push_back(w);
    layer->vertex_patch.push_back(patch);
  };
  for (int i = 0; i < count; ++i) {
    const double t = reach * i / (count - 1);
    const Vec3 p = t <= 1 ? shoulder + t * (elbow - shoulder) : elbow + (t - 1) * (wrist - elbow);
    add(p + Vec3{0, 0, 0.06}, t <= 1 ? kLShoulder : kLElbow);
  }
  for (int i = 0; i < torso_vertices; ++i) add({0.05 + 0.01 * i, 1.2, 0.12}, kVl1);
  const int32_t n = count + torso_vertices;
  for (int32_t i = 0; i + 2 < n; ++i)
    layer->mesh.faces.push_back({base + i, base + i + 1, base + i + 2});
  add_patch_report(layer, n - 2,
                   reach > 1 ? std::vector<int32_t>{kVl1, kLShoulder, kLElbow}
                             : std::vector<int32_t>{kVl1, kLShoulder},
                   area_fraction);
}

TEST(GarmentChoice, ClothSpanningAnArmAndTheTorsoIndicatesThatSidesWebWithItsReach) {
  const Template body = make_mannequin();
  const Pose rest = Pose::rest(body.skeleton);
  const GarmentChoiceSettings settings;
  ResidualLayer layer;
  add_arm_bridge(&layer, body.skeleton, 1.5, 31, 10, 0.05);  // to the middle of the forearm
  // A patch on the right arm alone (a loose sleeve) does not bridge it to the torso.
  add_strip(&layer, 1.3, 1.2, 5, {kRShoulder, kRElbow}, 0.03);
  const GarmentEvidence e = measure_garment_evidence(body.skeleton, rest, layer, settings);
  EXPECT_FALSE(e.robe_indicated);
  ASSERT_TRUE(e.arm_bridges[0].indicated) << e.reason;
  EXPECT_EQ(e.arm_bridges[0].patches, 1);
  EXPECT_DOUBLE_EQ(e.arm_bridges[0].area_fraction, 0.05);
  // The arm's vertices reach 1.5; the 0.9 quantile of 31 evenly spaced ones is near 1.35.
  EXPECT_NEAR(e.arm_bridges[0].reach, 0.9 * 1.5, 0.06);
  EXPECT_FALSE(e.arm_bridges[1].indicated) << "no bridge on the right";
  EXPECT_NE(e.reason.find("spanning the left arm and the torso (threshold 2 %)"), std::string::npos)
      << e.reason;
  const std::vector<MannequinShape> shapes = garment_variant_shapes(e);
  ASSERT_EQ(shapes.size(), 1u) << "a web alone: one variant";
  EXPECT_EQ(shapes[0].robe_hem_height_m, 0);
  EXPECT_NEAR(shapes[0].arm_web_reach[0], e.arm_bridges[0].reach, 1e-12);
  EXPECT_EQ(shapes[0].arm_web_reach[1], 0);

  GarmentChoiceSettings strict = settings;
  strict.min_arm_bridge_area_fraction = 0.1;
  EXPECT_FALSE(measure_garment_evidence(body.skeleton, rest, layer, strict).any_indicated())
      << "5 % is below a 10 % threshold";
  // Over the upper arm only: the web still reaches the elbow (the variant's shortest).
  ResidualLayer upper;
  add_arm_bridge(&upper, body.skeleton, 0.6, 11, 4, 0.04);
  const GarmentEvidence u = measure_garment_evidence(body.skeleton, rest, upper, settings);
  ASSERT_TRUE(u.arm_bridges[0].indicated) << u.reason;
  EXPECT_LT(u.arm_bridges[0].reach, 0.6);
  EXPECT_EQ(garment_variant_shapes(u)[0].arm_web_reach[0], kMinArmWebReach);
}

TEST(GarmentChoice, ARobeAndAWebAreTriedTogetherAndApartAndTheClosestKeptFitWins) {
  GarmentEvidence e;
  e.robe_indicated = true;
  e.hem_rest_height_m = 0.2;
  e.arm_bridges[1] = {0.04, 1, 2.6, true};  // past the wrist: clamped
  const std::vector<MannequinShape> shapes = garment_variant_shapes(e);
  ASSERT_EQ(shapes.size(), 3u);
  EXPECT_EQ(shapes[0].name(), "mannequin_robe_web_r");
  EXPECT_EQ(shapes[0].arm_web_reach[1], kMaxArmWebReach);
  EXPECT_EQ(shapes[1].name(), "mannequin_robe");
  EXPECT_EQ(shapes[2].name(), "mannequin_web_r");
  EXPECT_TRUE(garment_variant_shapes(GarmentEvidence{}).empty()) << "no evidence, no variant";

  const GarmentChoiceSettings s;
  const ControlMeasures body{0.30, 0.010};
  // The combination has the smallest residual layer but lies further from the scan than the
  // robe alone; the webs alone do not shrink the layer enough.
  const GarmentPick pick =
      pick_garment_variant(body, {{0.05, 0.013}, {0.06, 0.009}, {0.28, 0.008}}, s);
  EXPECT_EQ(pick.variant, 1);
  ASSERT_EQ(pick.choices.size(), 3u);
  EXPECT_TRUE(pick.choices[0].use_variant);
  EXPECT_FALSE(pick.choices[2].use_variant);
  EXPECT_EQ(pick_garment_variant(body, {{0.29, 0.009}}, s).variant, -1) << "none kept: the body";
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
        R"({"garment": {"max_fit_distance_ratio": 0}})",
        R"({"garment": {"min_arm_bridge_area_fraction": -1}})",
        R"({"garment": {"arm_reach_quantile": 1.5}})"}) {
    const Status s = apply_settings_json(bad, &p);
    EXPECT_FALSE(s.ok()) << bad;
    EXPECT_NE(std::string(s.message()).find("garment settings"), std::string::npos) << s;
  }
}

}  // namespace
}  // namespace scanrig
