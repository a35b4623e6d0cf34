#pragma once
// A small hand-made humanoid for the skeleton, kinematics and registration tests: the paper's 17
// joints in a plausible adult layout (1.75 m, A-pose with the arms 30 degrees from the body),
// the DOF axes and bounds of a human, and the extremity sites. It lets those tests run without
// the mannequin or MakeHuman templates, and its numbers are independent of theirs.
#include <cmath>
#include <random>
#include <vector>

#include "mesh/triangle_mesh.h"
#include "model/anatomical_dofs.h"
#include "model/skeleton.h"

namespace scanrig::testing {

/// Rest positions of the extremities, for sites and mesh.
struct HumanoidPoints {
  Vec3 head_top{0, 1.75, 0.0};
  Vec3 l_hand_tip, r_hand_tip, l_toe_tip, r_toe_tip;
};

inline Skeleton make_test_skeleton(HumanoidPoints* points_out = nullptr) {
  Skeleton s;
  auto& j = s.joints;
  const double arm_angle = 30.0 * M_PI / 180.0;
  const Vec3 l_arm_dir{std::sin(arm_angle), -std::cos(arm_angle), 0};
  const Vec3 r_arm_dir{-std::sin(arm_angle), -std::cos(arm_angle), 0};
  j[kRoot].rest_position = {0, 1.00, 0};
  j[kVl1].rest_position = {0, 1.12, -0.02};
  j[kSkullbase].rest_position = {0, 1.55, -0.02};
  j[kLSternoclavicular].rest_position = {0.03, 1.44, 0.04};
  j[kRSternoclavicular].rest_position = {-0.03, 1.44, 0.04};
  j[kLShoulder].rest_position = {0.19, 1.45, -0.01};
  j[kRShoulder].rest_position = {-0.19, 1.45, -0.01};
  j[kLElbow].rest_position = j[kLShoulder].rest_position + 0.29 * l_arm_dir;
  j[kRElbow].rest_position = j[kRShoulder].rest_position + 0.29 * r_arm_dir;
  j[kLWrist].rest_position = j[kLElbow].rest_position + 0.26 * l_arm_dir;
  j[kRWrist].rest_position = j[kRElbow].rest_position + 0.26 * r_arm_dir;
  j[kLHip].rest_position = {0.09, 0.94, 0.0};
  j[kRHip].rest_position = {-0.09, 0.94, 0.0};
  j[kLKnee].rest_position = {0.095, 0.51, 0.01};
  j[kRKnee].rest_position = {-0.095, 0.51, 0.01};
  j[kLAnkle].rest_position = {0.10, 0.09, -0.01};
  j[kRAnkle].rest_position = {-0.10, 0.09, -0.01};

  HumanoidPoints pts;
  pts.l_hand_tip = j[kLWrist].rest_position + 0.19 * l_arm_dir;
  pts.r_hand_tip = j[kRWrist].rest_position + 0.19 * r_arm_dir;
  pts.l_toe_tip = {0.11, 0.02, 0.17};
  pts.r_toe_tip = {-0.11, 0.02, 0.17};

  for (int i = 0; i < kJointCount; ++i) {
    j[i].parent = humanoid_parent(i);
    j[i].length_group = humanoid_length_group(i);
  }

  set_anatomical_dofs(&s);  // the makehuman template's DOFs (the same kind of rest pose)

  set_segment_axes(&s,
                   {pts.head_top, pts.l_hand_tip, pts.r_hand_tip, pts.l_toe_tip, pts.r_toe_tip});

  auto len = [&](int a, Vec3 b) { return distance(j[a].rest_position, b); };
  auto set_group = [&](int g, double rest) {
    s.length_groups[g] = LengthGroupSpec{rest, 0.6 * rest, 1.5 * rest};
  };
  set_group(kSpine, len(kRoot, j[kVl1].rest_position) + len(kVl1, j[kSkullbase].rest_position));
  set_group(kHead, len(kSkullbase, pts.head_top));
  set_group(kClavicle, len(kLSternoclavicular, j[kLShoulder].rest_position));
  set_group(kUpperArm, len(kLShoulder, j[kLElbow].rest_position));
  set_group(kForearm, len(kLElbow, j[kLWrist].rest_position));
  set_group(kHand, len(kLWrist, pts.l_hand_tip));
  set_group(kThigh, len(kLHip, j[kLKnee].rest_position));
  set_group(kShank, len(kLKnee, j[kLAnkle].rest_position));
  set_group(kFoot, len(kLAnkle, pts.l_toe_tip));

  s.sites = {{"head_top", kSkullbase, pts.head_top},
             {"l_hand_tip", kLWrist, pts.l_hand_tip},
             {"r_hand_tip", kRWrist, pts.r_hand_tip},
             {"l_toe_tip", kLAnkle, pts.l_toe_tip},
             {"r_toe_tip", kRAnkle, pts.r_toe_tip}};
  s.max_root_translation_m = 10.0;
  if (points_out) *points_out = pts;
  return s;
}

/// A random pose well inside the bounds (a fraction `spread` of each range around 0).
inline Pose random_pose(const Skeleton& s, std::mt19937& rng, double spread = 0.6) {
  Pose p = Pose::rest(s);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int k = 0;
  for (const JointSpec& j : s.joints) {
    for (const DofSpec& d : j.dofs) {
      p.dofs[k++] = spread * (d.lower_rad + u(rng) * (d.upper_rad - d.lower_rad));
    }
  }
  for (int g = 0; g < kLengthGroupCount; ++g) {
    p.lengths_m[g] = s.length_groups[g].rest_length_m * (0.85 + 0.3 * u(rng));
  }
  p.root_translation = {u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5};
  return p;
}

/// The nearest point of segment [a, b] to p, and its parameter.
inline double segment_parameter(Vec3 p, Vec3 a, Vec3 b) {
  const Vec3 ab = b - a;
  const double t = dot(p - a, ab) / squared_norm(ab);
  return t < 0 ? 0 : (t > 1 ? 1 : t);
}

/// A skinned surface: one closed tube (a ring-stacked cylinder with capped ends) per segment,
/// weights blended with the parent near each joint. Not one manifold body (tubes overlap), which
/// neither skinning nor registration need; the templates' own tests cover that.
inline TriangleMesh make_test_mesh(const Skeleton& s, const HumanoidPoints& pts) {
  TriangleMesh mesh;
  struct Seg {
    int bone;
    Vec3 a, b;
    double radius;
  };
  std::vector<Seg> segs;
  const auto& j = s.joints;
  auto child_end = [&](int bone) -> Vec3 {
    switch (bone) {
      case kRoot:
        return j[kVl1].rest_position;
      case kVl1:
        return j[kSkullbase].rest_position;
      case kSkullbase:
        return pts.head_top;
      case kLWrist:
        return pts.l_hand_tip;
      case kRWrist:
        return pts.r_hand_tip;
      case kLAnkle:
        return pts.l_toe_tip;
      case kRAnkle:
        return pts.r_toe_tip;
      default:
        return j[bone + 1].rest_position;  // sc->shoulder->elbow->wrist, hip->knee->ankle
    }
  };
  const double radii[kJointCount] = {0.15, 0.14, 0.09, 0.04, 0.05, 0.04, 0.03, 0.04, 0.05,
                                     0.04, 0.03, 0.08, 0.06, 0.04, 0.08, 0.06, 0.04};
  for (int b = 0; b < kJointCount; ++b)
    segs.push_back({b, j[b].rest_position, child_end(b), radii[b]});

  constexpr int kRings = 6, kSides = 8;
  for (const Seg& seg : segs) {
    const Vec3 axis = normalized(seg.b - seg.a);
    const Vec3 helper = std::abs(axis.y) < 0.9 ? Vec3{0, 1, 0} : Vec3{1, 0, 0};
    const Vec3 u = normalized(cross(axis, helper));
    const Vec3 v = cross(axis, u);
    const int base = mesh.vertex_count();
    for (int r = 0; r < kRings; ++r) {
      const double t = (r + 0.5) / kRings;
      const Vec3 c = seg.a + t * (seg.b - seg.a);
      for (int k = 0; k < kSides; ++k) {
        const double phi = 2 * M_PI * k / kSides;
        mesh.positions.push_back(c + seg.radius * (std::cos(phi) * u + std::sin(phi) * v));
        SkinInfluences inf;
        const int parent = j[seg.bone].parent;
        // Blend with the parent over the first third of the segment.
        const double w_parent = parent >= 0 && t < 0.33 ? 0.5 * (1.0 - t / 0.33) : 0.0;
        inf.bone = {seg.bone, parent >= 0 ? parent : 0, 0, 0};
        inf.weight = {1.0 - w_parent, w_parent, 0, 0};
        mesh.skin.push_back(inf);
      }
    }
    for (int r = 0; r + 1 < kRings; ++r) {
      for (int k = 0; k < kSides; ++k) {
        const int a = base + r * kSides + k, b = base + r * kSides + (k + 1) % kSides;
        const int c = a + kSides, d = b + kSides;
        mesh.faces.push_back({a, b, d});
        mesh.faces.push_back({a, d, c});
      }
    }
    // Caps: a centre vertex at each end.
    for (int end = 0; end < 2; ++end) {
      const int centre = mesh.vertex_count();
      mesh.positions.push_back(end == 0 ? seg.a + (0.5 / kRings) * (seg.b - seg.a)
                                        : seg.b - (0.5 / kRings) * (seg.b - seg.a));
      SkinInfluences inf;
      inf.bone = {seg.bone, 0, 0, 0};
      inf.weight = {1, 0, 0, 0};
      mesh.skin.push_back(inf);
      const int ring = base + (end == 0 ? 0 : (kRings - 1) * kSides);
      for (int k = 0; k < kSides; ++k) {
        const int a = ring + k, b = ring + (k + 1) % kSides;
        if (end == 0) {
          mesh.faces.push_back({centre, b, a});
        } else {
          mesh.faces.push_back({centre, a, b});
        }
      }
    }
  }
  return mesh;
}

}  // namespace scanrig::testing
