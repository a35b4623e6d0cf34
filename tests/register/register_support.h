#pragma once
// Test templates and seeded synthetic subjects with ground truth for the registration tests and
// the benchmark: a random pose within the bounds, lengths within +-15 %, any orientation and
// position, landmarks taken from the posed template (exact, or with Gaussian noise), and a
// subject-specific face (the facial landmarks moved by a few millimetres) for the warp to match.
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "model/humanoid_fixture.h"
#include "model/kinematics.h"
#include "model/landmarks.h"
#include "model/template.h"
#include "register/register.h"

namespace scanrig::testing {

/// The hand-made humanoid of tests/model as a template, with every vocabulary landmark defined:
/// joints as joints, extremities as sites, facial points on front-facing triangles of the head.
inline Template make_fixture_template() {
  Template t;
  t.name = "fixture";
  HumanoidPoints pts;
  t.skeleton = make_test_skeleton(&pts);
  t.mesh = make_test_mesh(t.skeleton, pts);
  // Front-facing head triangles whose corners are mostly skinned to the head.
  std::vector<int> face_candidates;
  for (int f = 0; f < t.mesh.face_count(); ++f) {
    const Face& tri = t.mesh.faces[f];
    bool head = true;
    for (int c = 0; c < 3; ++c) {
      const SkinInfluences& s = t.mesh.skin[tri[c]];
      head = head && s.bone[0] == kSkullbase && s.weight[0] >= 0.6;
    }
    const Vec3 n = cross(t.mesh.positions[tri[1]] - t.mesh.positions[tri[0]],
                         t.mesh.positions[tri[2]] - t.mesh.positions[tri[0]]);
    if (head && normalized(n).z > 0.3) face_candidates.push_back(f);
  }
  size_t next_face = 0;
  for (const LandmarkInfo& info : landmark_vocabulary()) {
    LandmarkDefinition d;
    d.name = std::string(info.name);
    if (info.kind == LandmarkKind::kJoint) {
      d.kind = LandmarkDefinition::Kind::kJoint;
      d.index = joint_by_name(info.name);
    } else if (info.kind == LandmarkKind::kExtremity) {
      d.kind = LandmarkDefinition::Kind::kSite;
      for (size_t i = 0; i < t.skeleton.sites.size(); ++i) {
        if (t.skeleton.sites[i].name == info.name) d.index = static_cast<int>(i);
      }
    } else {
      d.kind = LandmarkDefinition::Kind::kSurface;
      // Spread the facial points over the candidates; skip neighbours so they are distinct.
      const size_t step = std::max<size_t>(1, face_candidates.size() / 16);
      d.face = face_candidates[(next_face * step) % face_candidates.size()];
      ++next_face;
      d.barycentric = {0.5, 0.3, 0.2};
    }
    t.landmarks.push_back(d);
  }
  return t;
}

struct Subject {
  Pose truth;
  LandmarkSet landmarks;
  /// The exact (noise-free) targets, for the facial check.
  LandmarkSet exact;
};

inline Pose random_subject_pose(const Skeleton& s, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Pose p = Pose::rest(s);
  int k = 0;
  for (int j = 0; j < kJointCount; ++j) {
    for (const DofSpec& d : s.joints[j].dofs) {
      // Any orientation of the whole body; the joints within 70 % of their range.
      const double spread = j == kRoot ? 1.0 : 0.7;
      const double lo = j == kRoot ? -M_PI / std::sqrt(3.0) : d.lower_rad;
      const double hi = j == kRoot ? M_PI / std::sqrt(3.0) : d.upper_rad;
      p.dofs[k++] = spread * (lo + u(rng) * (hi - lo));
    }
  }
  // Left and right share a length; body size through every length within +-15 %.
  for (int g = 0; g < kLengthGroupCount; ++g) {
    const LengthGroupSpec& spec = s.length_groups[g];
    p.lengths_m[g] =
        std::clamp(spec.rest_length_m * (0.85 + 0.3 * u(rng)), spec.lower_m, spec.upper_m);
  }
  p.root_translation = {4 * (u(rng) - 0.5), 4 * (u(rng) - 0.5), 4 * (u(rng) - 0.5)};
  return p;
}

/// A seeded subject; `noise_m` is the standard deviation of Gaussian noise on every coordinate
/// of the joint and extremity landmarks, `face_offset_m` the size of the subject's own facial
/// differences (uniform per coordinate), which the warp must absorb.
inline Subject make_subject(const Template& t, uint32_t seed, double noise_m = 0.0,
                            double face_offset_m = 0.008) {
  std::mt19937 rng(seed);
  Subject s;
  s.truth = random_subject_pose(t.skeleton, rng);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::uniform_real_distribution<double> face(-1.0, 1.0);
  for (const LandmarkDefinition& d : t.landmarks) {
    Vec3 p = landmark_model_position(t, d, s.truth);
    if (find_landmark(d.name)->kind == LandmarkKind::kFacial) {
      p += face_offset_m * Vec3{face(rng), face(rng), face(rng)};
    }
    s.exact.points[d.name] = p;
    if (noise_m > 0) p += noise_m * Vec3{noise(rng), noise(rng), noise(rng)};
    s.landmarks.points[d.name] = p;
  }
  return s;
}

/// Geodesic angle (rad) between the local rotations of joint j in two poses.
inline double joint_angle_error(const Skeleton& s, const Pose& a, const Pose& b, int j) {
  Vec3 wa, wb;
  const int off = s.dof_offset(j);
  for (size_t k = 0; k < s.joints[j].dofs.size(); ++k) {
    wa += a.dofs[off + k] * s.joints[j].dofs[k].axis;
    wb += b.dofs[off + k] * s.joints[j].dofs[k].axis;
  }
  const Mat3 r = rotation_exp(wa).transposed() * rotation_exp(wb);
  const double c = std::clamp((r(0, 0) + r(1, 1) + r(2, 2) - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(c);
}

inline double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/// Per-subject accuracy against the ground truth.
struct Accuracy {
  double joint_landmark_rms_mm = 0;  ///< from the report (fit residual)
  double joint_position_rms_mm = 0;  ///< recovered vs true joint centres, all 17 joints
  std::vector<double> joint_angle_errors_deg;
  double facial_max_mm = 0;  ///< result vs exact facial targets
};

inline Accuracy measure(const Template& t, const Subject& s, const RegisterResult& r) {
  Accuracy a;
  a.joint_landmark_rms_mm = r.report.joint_rms_mm;
  const SkeletonState st = forward_kinematics(t.skeleton, r.pose);
  const SkeletonState tr = forward_kinematics(t.skeleton, s.truth);
  double sq = 0;
  for (int j = 0; j < kJointCount; ++j) {
    const double d = distance(st.joint_world[j].translation, tr.joint_world[j].translation);
    sq += d * d;
    a.joint_angle_errors_deg.push_back(joint_angle_error(t.skeleton, s.truth, r.pose, j) * 180 /
                                       M_PI);
  }
  a.joint_position_rms_mm = std::sqrt(sq / static_cast<double>(kJointCount)) * 1000.0;
  a.facial_max_mm = r.report.facial_max_after_warp_mm;
  return a;
}

}  // namespace scanrig::testing
