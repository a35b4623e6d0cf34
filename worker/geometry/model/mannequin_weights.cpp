// The mannequin's skin weights: each vertex's bone from the body part it lies on, diffused over
// the mesh graph (model/mannequin_detail.h).
#include "model/mannequin_detail.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <numeric>
#include <utility>
#include <vector>

namespace scanrig::mannequin_detail {
namespace {

// ---- Skin weights ----------------------------------------------------------------------------
double point_segment_distance(Vec3 p, Vec3 a, Vec3 b) {
  const Vec3 ab = b - a;
  const double t = std::clamp(dot(p - a, ab) / dot(ab, ab), 0.0, 1.0);
  return distance(p, a + t * ab);
}

// The bone whose segment a surface point belongs to: the part with the smallest distance,
// refined by the nearest bone segment on the trunk and neck.
int bone_of(int part, Vec3 p, const Skeleton& s) {
  const auto seg = [&](int j, Vec3 end) {
    return point_segment_distance(p, s.joints[j].rest_position, end);
  };
  switch (part) {
    case kPartHead:
      return kSkullbase;
    case kPartNeck:
      return seg(kVl1, kSkullbasePos) < seg(kSkullbase, s.sites[0].rest_position) ? kVl1
                                                                                  : kSkullbase;
    case kPartTorso: {
      const std::array<std::pair<double, int>, 4> c{{
          {seg(kRoot, kVl1Pos), kRoot},
          {seg(kVl1, kSkullbasePos), kVl1},
          {0.8 * seg(kLSternoclavicular, kShoulderPos), kLSternoclavicular},
          {0.8 * seg(kRSternoclavicular, mirror(kShoulderPos)), kRSternoclavicular},
      }};
      return std::min_element(c.begin(), c.end())->second;
    }
    default:
      break;
  }
  if (part >= kPartRobe) return kRoot;  // robe_weights() and arm_web_weights() blend them
  const bool left = part < kPartUpperArmR;
  static constexpr int kLeft[kSidePartCount] = {kLShoulder, kLElbow, kLWrist,
                                                kLHip,      kLKnee,  kLAnkle};
  static constexpr int kRight[kSidePartCount] = {kRShoulder, kRElbow, kRWrist,
                                                 kRHip,      kRKnee,  kRAnkle};
  const int i = (part - kPartUpperArmL) % kSidePartCount;
  return left ? kLeft[i] : kRight[i];
}

// The robe's weights (kept out of the diffusion), as game rigs skin a skirt: the waist follows the
// pelvis, lower down the thighs take over and below the knees the shanks; across the front and back
// the left leg's share rises smoothly from near the right hip to near the left hip, so the cloth
// between the legs follows both of them half and half and the sides follow their own leg.
// Everything in front of, behind or beside a leg follows that leg alone (else a knee swinging
// forward would pass through cloth that lags behind it); only the cloth between the hip joints
// blends.
std::array<double, kJointCount> robe_weights(Vec3 p) {
  const auto smoothstep = [](double t) {
    t = std::clamp(t, 0.0, 1.0);
    return t * t * (3 - 2 * t);
  };
  const double legs = smoothstep((kRootPos.y - p.y) / (kRootPos.y - kHipPos.y + 0.10));
  const double shank = smoothstep((kKneePos.y + 0.05 - p.y) / 0.20);
  // The blend spans 0.8 of the hip joints' spacing: narrower keeps more of the cloth in front
  // of a knee on that knee (the walk clips' deepest pass 11.2 mm inside a knee with the full
  // spacing, 6.3 mm with 0.8); much narrower (0.4) shears the middle panels between the legs.
  constexpr double kBlendHalfWidthM = 0.8 * kHipPos.x;
  const double left = smoothstep(0.5 + p.x / (2 * kBlendHalfWidthM));
  std::array<double, kJointCount> w{};
  w[kRoot] = 1 - legs;
  w[kLHip] = legs * left * (1 - shank);
  w[kLKnee] = legs * left * shank;
  w[kRHip] = legs * (1 - left) * (1 - shank);
  w[kRKnee] = legs * (1 - left) * shank;
  return w;
}

// An arm web's weights (kept out of the diffusion), `p` in the left side's coordinates: by the
// angle around the shoulder in the web's plane, from the torso's edge (the torso alone) to the
// arm's axis (the arm alone), smoothstepped, so a hanging arm folds the web between itself and
// the torso the way a cloak between them is carried. The arm's share goes to the shoulder, handing
// over to the elbow around the elbow; the torso's to vl1 at the chest, handing over to the pelvis
// (humanoid_root) from vl1's height down to the root's.
std::array<double, kJointCount> arm_web_weights(double reach, Vec3 p, bool left) {
  const auto smoothstep = [](double t) {
    t = std::clamp(t, 0.0, 1.0);
    return t * t * (3 - 2 * t);
  };
  const ArmWeb web = arm_web(reach);
  const Vec3 v = p - web.shoulder;
  const double arm_angle = std::atan2(kArmDir.y, kArmDir.x);
  const double torso_angle = std::atan2(web.torso.y - web.shoulder.y, web.torso.x - web.shoulder.x);
  const double arm = smoothstep((std::atan2(v.y, v.x) - torso_angle) / (arm_angle - torso_angle));
  const double elbow = smoothstep((dot(v, kArmDir) / kUpperArmLength - 0.9) / 0.2);
  const double pelvis = smoothstep((kVl1Pos.y - p.y) / (kVl1Pos.y - kRootPos.y));
  std::array<double, kJointCount> w{};
  w[left ? kLShoulder : kRShoulder] = arm * (1 - elbow);
  w[left ? kLElbow : kRElbow] = arm * elbow;
  w[kVl1] = (1 - arm) * (1 - pelvis);
  w[kRoot] = (1 - arm) * pelvis;
  return w;
}

}  // namespace

// One-hot part labels diffused over the mesh graph: smooth, and unlike Euclidean falloffs they
// never leak between limbs that are close in space (the thighs, an arm and the chest).
std::vector<SkinInfluences> skin_weights(const MannequinShape& shape, const MeshData& m,
                                         const Skeleton& s) {
  const size_t n = m.positions.size();
  std::vector<std::array<double, kJointCount>> w(n);
  // The robe's weights are smooth by construction and meet the body's where they join (pelvis
  // at the waist, one shank each where the legs leave the hem); diffusing them would leak one
  // leg's weight onto cloth over the other. The webs' likewise (the arm at the arm, the torso
  // at the torso).
  std::vector<uint8_t> fixed(n, 0);
  for (size_t i = 0; i < n; ++i) {
    PartDistances parts;
    body_sdf(shape, m.positions[i], &parts);
    const int part = static_cast<int>(std::min_element(parts.begin(), parts.end()) - parts.begin());
    if (part == kPartRobe) {
      w[i] = robe_weights(m.positions[i]);
      fixed[i] = 1;
    } else if (part == kPartWebL || part == kPartWebR) {
      const bool left = part == kPartWebL;
      w[i] = arm_web_weights(shape.arm_web_reach[left ? 0 : 1],
                             left ? m.positions[i] : mirror(m.positions[i]), left);
      fixed[i] = 1;
    } else {
      w[i].fill(0.0);
      w[i][bone_of(part, m.positions[i], s)] = 1.0;
    }
  }
  std::vector<std::vector<int32_t>> nbr(n);
  for (const Face& f : m.faces) {
    for (int c = 0; c < 3; ++c) {
      nbr[f[c]].push_back(f[(c + 1) % 3]);  // each directed edge once: every neighbour once
    }
  }
  std::vector<std::array<double, kJointCount>> next(n);
  for (int it = 0; it < 10; ++it) {
    for (size_t i = 0; i < n; ++i) {
      std::array<double, kJointCount> avg{};
      for (const int32_t j : nbr[i]) {
        for (int b = 0; b < kJointCount; ++b) avg[b] += w[j][b];
      }
      const double inv = nbr[i].empty() ? 0.0 : 1.0 / static_cast<double>(nbr[i].size());
      for (int b = 0; b < kJointCount; ++b) {
        next[i][b] = fixed[i] ? w[i][b] : 0.5 * w[i][b] + 0.5 * avg[b] * inv;
      }
    }
    std::swap(w, next);
  }
  std::vector<SkinInfluences> skin(n);
  for (size_t i = 0; i < n; ++i) {
    std::array<int, kJointCount> order;
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return w[i][a] > w[i][b]; });
    double sum = 0;
    for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
      // Influences below 1 % are dropped: they only add cost.
      if (w[i][order[k]] >= 0.01) sum += w[i][order[k]];
    }
    int slot = 0;
    for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
      const double v = w[i][order[k]];
      if (v < 0.01) continue;
      skin[i].bone[slot] = order[k];
      skin[i].weight[slot] = v / sum;
      ++slot;
    }
  }
  return skin;
}

}  // namespace scanrig::mannequin_detail
