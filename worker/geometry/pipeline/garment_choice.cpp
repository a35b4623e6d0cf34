#include "pipeline/garment_choice.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "absl/strings/str_cat.h"
#include "model/kinematics.h"

namespace scanrig {
namespace {

constexpr std::array<int, 3> kLeftLeg = {kLHip, kLKnee, kLAnkle};
constexpr std::array<int, 3> kRightLeg = {kRHip, kRKnee, kRAnkle};
constexpr std::array<std::array<int, 3>, 2> kArms = {
    {{kLShoulder, kLElbow, kLWrist}, {kRShoulder, kRElbow, kRWrist}}};
constexpr std::array<int, 4> kTorso = {kRoot, kVl1, kLSternoclavicular, kRSternoclavicular};

template <size_t N>
bool has_any(const std::vector<int32_t>& bones, const std::array<int, N>& of) {
  return std::any_of(of.begin(), of.end(), [&](int b) {
    return std::find(bones.begin(), bones.end(), b) != bones.end();
  });
}

// A leg as a polyline: hip, knee, ankle, toe tip.
using LegPoints = std::array<Vec3, 4>;

// The two legs' polylines, posed by `pose` (or at rest for the rest pose). A skeleton without
// toe-tip sites ends its legs at the ankles (the last segment has zero length).
std::array<LegPoints, 2> leg_polylines(const Skeleton& skeleton, const Pose& pose) {
  const SkeletonState state = forward_kinematics(skeleton, pose);
  std::array<LegPoints, 2> legs;
  const std::array<const char*, 2> toes = {"l_toe_tip", "r_toe_tip"};
  for (int side = 0; side < 2; ++side) {
    const auto& joints = side == 0 ? kLeftLeg : kRightLeg;
    for (int k = 0; k < 3; ++k) legs[side][k] = state.joint_world[joints[k]].translation;
    legs[side][3] = legs[side][2];
    for (const SiteSpec& site : skeleton.sites) {
      if (site.name == toes[side]) {
        legs[side][3] = bone_point(skeleton, state, site.joint, site.rest_position);
      }
    }
  }
  return legs;
}

struct PolylinePoint {
  double position = 0;  ///< 0 at the first point, 3 at the last
  double squared_distance = 0;
};

// The point of a polyline of 4 points nearest to `q`.
PolylinePoint polyline_position(Vec3 q, const std::array<Vec3, 4>& line) {
  PolylinePoint best{0, std::numeric_limits<double>::infinity()};
  for (int s = 0; s < 3; ++s) {
    const Vec3 a = line[s], b = line[s + 1];
    const Vec3 ab = b - a;
    const double t = std::clamp(dot(q - a, ab) / std::max(dot(ab, ab), 1e-12), 0.0, 1.0);
    const double d = squared_norm(q - (a + t * ab));
    if (d < best.squared_distance) best = {s + t, d};
  }
  return best;
}

// Position of `q` along the nearer leg (0 hip, 1 knee, 2 ankle, 3 toe tip).
double leg_position(Vec3 q, const std::array<LegPoints, 2>& legs) {
  const PolylinePoint left = polyline_position(q, legs[0]);
  const PolylinePoint right = polyline_position(q, legs[1]);
  return right.squared_distance < left.squared_distance ? right.position : left.position;
}

// Height of leg position `u` on the rest pose's legs, the mean of left and right.
double rest_height(const Skeleton& skeleton, double u) {
  const int s = std::clamp(static_cast<int>(u), 0, 2);
  const double t = u - s;
  double y = 0;
  for (const LegPoints& leg : leg_polylines(skeleton, Pose::rest(skeleton))) {
    y += 0.5 * (leg[s].y + t * (leg[s + 1].y - leg[s].y));
  }
  return y;
}

// An arm as a polyline: shoulder, elbow, wrist, hand tip (posed; the wrist again without a
// hand-tip site).
std::array<Vec3, 4> arm_polyline(const Skeleton& skeleton, const SkeletonState& state, int side) {
  std::array<Vec3, 4> arm;
  for (int k = 0; k < 3; ++k) arm[k] = state.joint_world[kArms[side][k]].translation;
  arm[3] = arm[2];
  for (const SiteSpec& site : skeleton.sites) {
    if (site.name == (side == 0 ? "l_hand_tip" : "r_hand_tip")) {
      arm[3] = bone_point(skeleton, state, site.joint, site.rest_position);
    }
  }
  return arm;
}

double quantile(std::vector<double> values, double q) {
  const size_t k =
      std::min(values.size() - 1, static_cast<size_t>(q * static_cast<double>(values.size())));
  std::nth_element(values.begin(), values.begin() + k, values.end());
  return values[k];
}

int32_t dominant_bone(const SkinInfluences& w) {
  return w.bone[std::max_element(w.weight.begin(), w.weight.end()) - w.weight.begin()];
}

// Each side's arm bridge: the patches spanning that arm and the torso, and how far down the arm
// their vertices that follow the arm reach.
void measure_arm_bridges(const Skeleton& skeleton, const Pose& pose, const ResidualLayer& residual,
                         const GarmentChoiceSettings& settings, GarmentEvidence* e) {
  const std::vector<ResidualPatch>& patches = residual.report.patches;
  const bool skinned = residual.vertex_patch.size() == residual.mesh.positions.size() &&
                       residual.mesh.skin.size() == residual.mesh.positions.size();
  const SkeletonState state = forward_kinematics(skeleton, pose);
  for (int side = 0; side < 2; ++side) {
    GarmentEvidence::ArmBridge& bridge = e->arm_bridges[side];
    std::vector<uint8_t> bridging(patches.size(), 0);
    for (size_t p = 0; p < patches.size(); ++p) {
      if (has_any(patches[p].bones, kArms[side]) && has_any(patches[p].bones, kTorso)) {
        bridging[p] = 1;
        bridge.area_fraction += patches[p].area_fraction;
        ++bridge.patches;
      }
    }
    if (bridge.patches == 0 || !skinned) continue;
    const std::array<Vec3, 4> arm = arm_polyline(skeleton, state, side);
    std::vector<double> positions;
    for (size_t v = 0; v < residual.mesh.positions.size(); ++v) {
      const int32_t p = residual.vertex_patch[v];
      const int32_t bone = dominant_bone(residual.mesh.skin[v]);
      if (p < 0 || !bridging[p]) continue;
      if (std::find(kArms[side].begin(), kArms[side].end(), bone) == kArms[side].end()) continue;
      positions.push_back(polyline_position(residual.mesh.positions[v], arm).position);
    }
    if (!positions.empty()) bridge.reach = quantile(positions, settings.arm_reach_quantile);
    bridge.indicated = settings.enabled && bridge.reach > 0 &&
                       bridge.area_fraction >= settings.min_arm_bridge_area_fraction;
  }
}

}  // namespace

std::vector<MannequinShape> garment_variant_shapes(const GarmentEvidence& evidence) {
  MannequinShape all;
  if (evidence.robe_indicated) all.robe_hem_height_m = evidence.hem_rest_height_m;
  for (int side = 0; side < 2; ++side) {
    if (evidence.arm_bridges[side].indicated) {
      // A web reaches at least past the elbow and at most to the wrist (the variant's range).
      all.arm_web_reach[side] =
          std::clamp(evidence.arm_bridges[side].reach, kMinArmWebReach, kMaxArmWebReach);
    }
  }
  if (all.plain()) return {};
  std::vector<MannequinShape> shapes = {all};
  const bool webs = all.arm_web_reach[0] > 0 || all.arm_web_reach[1] > 0;
  if (all.robe_hem_height_m > 0 && webs) {
    MannequinShape robe, arms = all;
    robe.robe_hem_height_m = all.robe_hem_height_m;
    arms.robe_hem_height_m = 0;
    shapes.push_back(robe);
    shapes.push_back(arms);
  }
  return shapes;
}

GarmentEvidence measure_garment_evidence(const Skeleton& skeleton, const Pose& pose,
                                         const ResidualLayer& residual,
                                         const GarmentChoiceSettings& settings) {
  GarmentEvidence e;
  const std::vector<ResidualPatch>& patches = residual.report.patches;
  std::vector<uint8_t> bridging(patches.size(), 0);
  for (size_t p = 0; p < patches.size(); ++p) {
    if (has_any(patches[p].bones, kLeftLeg) && has_any(patches[p].bones, kRightLeg)) {
      bridging[p] = 1;
      e.leg_bridge_area_fraction += patches[p].area_fraction;
      ++e.leg_bridge_patches;
    }
  }
  if (e.leg_bridge_patches > 0 && residual.vertex_patch.size() == residual.mesh.positions.size()) {
    const std::array<LegPoints, 2> legs = leg_polylines(skeleton, pose);
    std::vector<double> positions;
    for (size_t v = 0; v < residual.mesh.positions.size(); ++v) {
      const int32_t p = residual.vertex_patch[v];
      if (p >= 0 && bridging[p]) {
        positions.push_back(leg_position(residual.mesh.positions[v], legs));
      }
    }
    if (!positions.empty()) {
      e.hem_leg_position = quantile(std::move(positions), settings.hem_quantile);
      e.hem_rest_height_m = rest_height(skeleton, e.hem_leg_position);
    }
  }
  e.robe_indicated = settings.enabled && e.hem_leg_position > 0 &&
                     e.leg_bridge_area_fraction >= settings.min_leg_bridge_area_fraction;
  e.reason = absl::StrCat(absl::SixDigits(100 * e.leg_bridge_area_fraction),
                          " % of the scan's area is outside the body's "
                          "normal volumes in ",
                          e.leg_bridge_patches, " patches spanning both legs (threshold ",
                          absl::SixDigits(100 * settings.min_leg_bridge_area_fraction), " %)");
  if (e.leg_bridge_patches > 0) {
    absl::StrAppend(&e.reason, "; they reach ", absl::SixDigits(e.hem_leg_position),
                    " along the legs (0 hips, 1 knees, 2 ankles, 3 toe tips)");
  }
  measure_arm_bridges(skeleton, pose, residual, settings, &e);
  for (int side = 0; side < 2; ++side) {
    const GarmentEvidence::ArmBridge& b = e.arm_bridges[side];
    absl::StrAppend(&e.reason, "; ", absl::SixDigits(100 * b.area_fraction), " % in ", b.patches,
                    " patches spanning the ", side == 0 ? "left" : "right",
                    " arm and the torso (threshold ",
                    absl::SixDigits(100 * settings.min_arm_bridge_area_fraction), " %)");
    if (b.patches > 0) {
      absl::StrAppend(&e.reason, ", reaching ", absl::SixDigits(b.reach),
                      " along the arm (0 shoulder, 1 elbow, 2 wrist, 3 hand tip)");
    }
  }
  if (!settings.enabled) absl::StrAppend(&e.reason, "; garment variants are disabled");
  return e;
}

LandmarkSet robe_landmarks(const LandmarkSet& landmarks, const Skeleton& skeleton,
                           const GarmentEvidence& evidence, const GarmentChoiceSettings& settings,
                           std::vector<std::string>* moved) {
  LandmarkSet out = landmarks;
  if (!settings.straighten_covered_knees || evidence.hem_leg_position <= 1) return out;
  struct Side {
    const char* hip;
    const char* knee;
    const char* ankle;
    int hip_joint, knee_joint, ankle_joint;
  };
  static constexpr std::array<Side, 2> kSides = {
      {{"l_hip", "l_knee", "l_ankle", kLHip, kLKnee, kLAnkle},
       {"r_hip", "r_knee", "r_ankle", kRHip, kRKnee, kRAnkle}}};
  for (const Side& side : kSides) {
    const auto knee = out.points.find(side.knee);
    const auto hip = landmarks.points.find(side.hip);
    const auto ankle = landmarks.points.find(side.ankle);
    if (knee == out.points.end() || hip == landmarks.points.end() ||
        ankle == landmarks.points.end()) {
      continue;
    }
    const double thigh = distance(skeleton.joints[side.hip_joint].rest_position,
                                  skeleton.joints[side.knee_joint].rest_position);
    const double shank = distance(skeleton.joints[side.knee_joint].rest_position,
                                  skeleton.joints[side.ankle_joint].rest_position);
    const double t = thigh / std::max(thigh + shank, 1e-9);
    knee->second = hip->second + t * (ankle->second - hip->second);
    if (moved != nullptr) moved->push_back(side.knee);
  }
  return out;
}

GarmentChoice choose_garment_variant(const ControlMeasures& body, const ControlMeasures& variant,
                                     const GarmentChoiceSettings& settings) {
  GarmentChoice c;
  const bool smaller_residual =
      variant.residual_area_fraction <= settings.max_residual_ratio * body.residual_area_fraction;
  const bool fits = variant.fit_rms_m <= settings.max_fit_distance_ratio * body.fit_rms_m;
  c.use_variant = smaller_residual && fits;
  c.reason = absl::StrCat("residual layer ", absl::SixDigits(100 * variant.residual_area_fraction),
                          " % of the scan's area with the variant against ",
                          absl::SixDigits(100 * body.residual_area_fraction),
                          " % with the body (kept if at most ",
                          absl::SixDigits(100 * settings.max_residual_ratio), " % of it); fit RMS ",
                          absl::SixDigits(1e3 * variant.fit_rms_m), " mm against ",
                          absl::SixDigits(1e3 * body.fit_rms_m), " mm (kept if at most ",
                          absl::SixDigits(settings.max_fit_distance_ratio), " times it)");
  return c;
}

GarmentPick pick_garment_variant(const ControlMeasures& body,
                                 const std::vector<ControlMeasures>& variants,
                                 const GarmentChoiceSettings& settings) {
  GarmentPick pick;
  for (size_t i = 0; i < variants.size(); ++i) {
    pick.choices.push_back(choose_garment_variant(body, variants[i], settings));
    if (pick.choices.back().use_variant &&
        (pick.variant < 0 || variants[i].fit_rms_m < variants[pick.variant].fit_rms_m)) {
      pick.variant = static_cast<int>(i);
    }
  }
  return pick;
}

}  // namespace scanrig
