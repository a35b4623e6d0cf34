#include "model/mannequin.h"

#include <spdlog/spdlog.h>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <mutex>
#include <numeric>
#include <optional>
#include <unordered_map>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/stopwatch.h"
#include "mesh/isotropic_remesh.h"
#include "model/landmarks.h"

#include "model/mannequin_detail.h"

namespace scanrig {

using namespace mannequin_detail;

namespace {

// ---- Rays for landmarks and sites ------------------------------------------------------------
struct RayHit {
  int face = -1;
  double t = 0;
  Vec3 barycentric;
};

// The first face hit by the ray (Moller-Trumbore). From a point inside the body that is the
// surface point in that direction.
RayHit cast_ray(const MeshData& m, Vec3 origin, Vec3 dir) {
  RayHit best;
  best.t = 1e300;
  for (size_t f = 0; f < m.faces.size(); ++f) {
    const Vec3 a = m.positions[m.faces[f][0]], b = m.positions[m.faces[f][1]],
               c = m.positions[m.faces[f][2]];
    const Vec3 e1 = b - a, e2 = c - a;
    const Vec3 pv = cross(dir, e2);
    const double det = dot(e1, pv);
    if (std::abs(det) < 1e-14) continue;
    const Vec3 tv = origin - a;
    const double u = dot(tv, pv) / det;
    if (u < 0 || u > 1) continue;
    const Vec3 qv = cross(tv, e1);
    const double v = dot(dir, qv) / det;
    if (v < 0 || u + v > 1) continue;
    const double t = dot(e2, qv) / det;
    if (t > 1e-9 && t < best.t) {
      best = {static_cast<int>(f), t, Vec3{1 - u - v, u, v}};
    }
  }
  return best;
}

// ---- Skeleton --------------------------------------------------------------------------------
DofSpec skeleton_dof(std::string name, Vec3 axis, double lo_deg, double hi_deg) {
  return DofSpec{std::move(name), normalized(axis), deg(lo_deg), deg(hi_deg)};
}

Skeleton build_skeleton(const MeshData& m) {
  Skeleton s;
  auto& J = s.joints;
  const auto set = [&](int j, int parent, Vec3 pos, int group) {
    J[j].parent = parent;
    J[j].rest_position = pos;
    J[j].length_group = group;
  };
  set(kRoot, -1, kRootPos, kSpine);
  set(kVl1, kRoot, kVl1Pos, kSpine);
  set(kSkullbase, kVl1, kSkullbasePos, kHead);
  // Flexion bends forward (+Z); lateral bending about +Z tilts the top to the subject's left.
  J[kRoot].dofs = {skeleton_dof("humanoid_root.rx", {1, 0, 0}, -180, 180),
                   skeleton_dof("humanoid_root.ry", {0, 1, 0}, -180, 180),
                   skeleton_dof("humanoid_root.rz", {0, 0, 1}, -180, 180)};
  J[kVl1].dofs = {skeleton_dof("vl1.flexion", {1, 0, 0}, -30, 70),
                  skeleton_dof("vl1.lateral", {0, 0, -1}, -35, 35),
                  skeleton_dof("vl1.twist", {0, 1, 0}, -45, 45)};
  J[kSkullbase].dofs = {skeleton_dof("skullbase.flexion", {1, 0, 0}, -50, 60),
                        skeleton_dof("skullbase.lateral", {0, 0, -1}, -40, 40),
                        skeleton_dof("skullbase.twist", {0, 1, 0}, -70, 70)};

  // Limb axes for the left side; the right side mirrors them (mirror_axis).
  const Vec3 elbow_axis = normalized(cross(kArmDir, {0, 0, 1}));  // flexion brings the hand forward
  const Vec3 wrist_flex_axis = normalized(cross(kArmDir, kPalmNormal));  // towards the palm
  for (int side = 0; side < 2; ++side) {
    const bool left = side == 0;
    const std::string pre = left ? "l_" : "r_";
    const auto P = [&](Vec3 p) { return left ? p : mirror(p); };
    const auto A = [&](Vec3 a) { return left ? a : mirror_axis(a); };
    const int sc = left ? kLSternoclavicular : kRSternoclavicular;
    const int sh = left ? kLShoulder : kRShoulder;
    const int el = left ? kLElbow : kRElbow;
    const int wr = left ? kLWrist : kRWrist;
    const int hip = left ? kLHip : kRHip;
    const int kn = left ? kLKnee : kRKnee;
    const int an = left ? kLAnkle : kRAnkle;
    set(sc, kVl1, P(kScPos), kClavicle);
    set(sh, sc, P(kShoulderPos), kUpperArm);
    set(el, sh, P(kElbowPos), kForearm);
    set(wr, el, P(kWristPos), kHand);
    set(hip, kRoot, P(kHipPos), kThigh);
    set(kn, hip, P(kKneePos), kShank);
    set(an, kn, P(kAnklePos), kFoot);
    J[sc].dofs = {skeleton_dof(pre + "sternoclavicular.elevation", A({0, 0, 1}), -10, 30),
                  skeleton_dof(pre + "sternoclavicular.protraction", A({0, -1, 0}), -20, 25)};
    // Rest: arm 50 degrees abducted from hanging, so adduction to hanging is -50.
    J[sh].dofs = {skeleton_dof(pre + "shoulder.flexion", A({-1, 0, 0}), -50, 150),
                  skeleton_dof(pre + "shoulder.abduction", A({0, 0, 1}), -55, 120),
                  skeleton_dof(pre + "shoulder.twist", A(kArmDir), -70, 70)};
    J[el].dofs = {skeleton_dof(pre + "elbow.flexion", A(elbow_axis), 0, 150)};
    J[wr].dofs = {skeleton_dof(pre + "wrist.flexion", A(wrist_flex_axis), -70, 80),
                  skeleton_dof(pre + "wrist.deviation", A(kPalmNormal), -25, 35)};
    // Hip flexion swings the thigh forward; knee flexion the shank backward.
    J[hip].dofs = {skeleton_dof(pre + "hip.flexion", A({-1, 0, 0}), -25, 120),
                   skeleton_dof(pre + "hip.abduction", A({0, 0, 1}), -25, 45),
                   skeleton_dof(pre + "hip.twist", A({0, -1, 0}), -40, 40)};
    J[kn].dofs = {skeleton_dof(pre + "knee.flexion", A({1, 0, 0}), 0, 150)};
    J[an].dofs = {skeleton_dof(pre + "ankle.flexion", A({-1, 0, 0}), -50, 20)};  // + = dorsiflexion
  }

  // Sites on the surface: first hit along the limb from inside.
  const auto surface_hit = [&](Vec3 origin, Vec3 dir) {
    const RayHit h = cast_ray(m, origin, normalized(dir));
    return origin + h.t * normalized(dir);
  };
  // Each side is cast on its own: the mesh is symmetric only up to its resolution.
  const Vec3 head_top = surface_hit({0, 1.62, -0.005}, {0, 1, 0});
  const Vec3 hand_tip = surface_hit(kWristPos + 0.1 * kArmDir, kArmDir);
  const Vec3 toe_tip = surface_hit({0.113, 0.028, 0.10}, {0, 0, 1});
  const Vec3 r_hand_tip = surface_hit(mirror(kWristPos + 0.1 * kArmDir), mirror(kArmDir));
  const Vec3 r_toe_tip = surface_hit({-0.113, 0.028, 0.10}, {0, 0, 1});
  s.sites = {{"head_top", kSkullbase, head_top},
             {"l_hand_tip", kLWrist, hand_tip},
             {"r_hand_tip", kRWrist, r_hand_tip},
             {"l_toe_tip", kLAnkle, toe_tip},
             {"r_toe_tip", kRAnkle, r_toe_tip}};

  // Segment axes: towards the child joint (or site) the bone ends at.
  const auto axis = [&](int j, Vec3 end) {
    J[j].segment_axis = normalized(end - J[j].rest_position);
  };
  axis(kRoot, kVl1Pos);
  axis(kVl1, kSkullbasePos);
  axis(kSkullbase, head_top);
  for (int side = 0; side < 2; ++side) {
    const bool left = side == 0;
    const auto P = [&](Vec3 p) { return left ? p : mirror(p); };
    axis(left ? kLSternoclavicular : kRSternoclavicular, P(kShoulderPos));
    axis(left ? kLShoulder : kRShoulder, P(kElbowPos));
    axis(left ? kLElbow : kRElbow, P(kWristPos));
    axis(left ? kLWrist : kRWrist, left ? hand_tip : r_hand_tip);
    axis(left ? kLHip : kRHip, P(kKneePos));
    axis(left ? kLKnee : kRKnee, P(kAnklePos));
    axis(left ? kLAnkle : kRAnkle, left ? toe_tip : r_toe_tip);
  }

  // Rest lengths: the spine is the path root -> vl1 -> skullbase; the others joint to joint
  // (or site). Bounds +-30 % leave room for any real adult and for synth's +-15 %.
  std::array<double, kLengthGroupCount> len{};
  len[kSpine] = distance(kRootPos, kVl1Pos) + distance(kVl1Pos, kSkullbasePos);
  len[kHead] = distance(kSkullbasePos, head_top);
  len[kClavicle] = distance(kScPos, kShoulderPos);
  len[kUpperArm] = kUpperArmLength;
  len[kForearm] = kForearmLength;
  len[kHand] = distance(kWristPos, hand_tip);
  len[kThigh] = distance(kHipPos, kKneePos);
  len[kShank] = distance(kKneePos, kAnklePos);
  len[kFoot] = distance(kAnklePos, toe_tip);
  for (int g = 0; g < kLengthGroupCount; ++g) {
    s.length_groups[g] = {len[g], 0.7 * len[g], 1.3 * len[g]};
  }
  s.max_root_translation_m = 10.0;
  return s;
}

std::vector<Vec3> vertex_normals(const MeshData& m) {
  std::vector<Vec3> n(m.positions.size());
  for (const Face& f : m.faces) {
    const Vec3 a = m.positions[f[0]], b = m.positions[f[1]], c = m.positions[f[2]];
    const Vec3 fn = cross(b - a, c - a);
    for (int k = 0; k < 3; ++k) n[f[k]] += fn;
  }
  for (Vec3& v : n) v = normalized(v);
  return n;
}

// ---- Landmarks -------------------------------------------------------------------------------
struct FacialRay {
  const char* name;
  Vec3 origin;
  Vec3 direction;
};

// Facial definition points (MPEG-4 FDP) as rays from inside the head to the surface.
const std::vector<FacialRay>& facial_rays() {
  static const std::vector<FacialRay> rays = {
      {"fdp_2.1", {0, 1.585, 0.04}, {0, -1, 0.25}},      // bottom of the chin
      {"fdp_2.10", {0, 1.545, 0.0}, {0, 0, 1}},          // chin boss
      {"fdp_3.5", {0.033, 1.656, 0.0}, {0, 0, 1}},       // left pupil
      {"fdp_3.6", {-0.033, 1.656, 0.0}, {0, 0, 1}},      // right pupil
      {"fdp_3.7", {0.051, 1.656, 0.0}, {0, 0, 1}},       // left eye, outer corner
      {"fdp_3.8", {-0.016, 1.656, 0.0}, {0, 0, 1}},      // right eye, inner corner
      {"fdp_3.11", {0.016, 1.656, 0.0}, {0, 0, 1}},      // left eye, inner corner
      {"fdp_3.12", {-0.051, 1.656, 0.0}, {0, 0, 1}},     // right eye, outer corner
      {"fdp_8.1", {0, 1.580, 0.0}, {0, 0, 1}},           // upper lip, middle
      {"fdp_8.2", {0, 1.562, 0.0}, {0, 0, 1}},           // lower lip, middle
      {"fdp_8.3", {0.025, 1.571, 0.0}, {0, 0, 1}},       // left mouth corner
      {"fdp_8.4", {-0.025, 1.571, 0.0}, {0, 0, 1}},      // right mouth corner
      {"fdp_9.1", {0.014, 1.603, 0.0}, {0, 0, 1}},       // left nostril border
      {"fdp_9.2", {-0.014, 1.603, 0.0}, {0, 0, 1}},      // right nostril border
      {"fdp_9.3", {0, 1.607, 0.0}, {0, 0, 1}},           // nose tip
      {"fdp_11.1", {0, 1.655, 0.0}, {0, 0.707, 0.707}},  // hairline, middle
  };
  return rays;
}

std::vector<LandmarkDefinition> landmark_definitions(const MeshData& m, const Skeleton& s) {
  std::vector<LandmarkDefinition> defs;
  for (const LandmarkInfo& info : landmark_vocabulary()) {
    LandmarkDefinition d;
    d.name = std::string(info.name);
    if (const int j = joint_by_name(info.name); j >= 0) {
      d.kind = LandmarkDefinition::Kind::kJoint;
      d.index = j;
      defs.push_back(d);
      continue;
    }
    bool found = false;
    for (size_t i = 0; i < s.sites.size(); ++i) {
      if (s.sites[i].name == info.name) {
        d.kind = LandmarkDefinition::Kind::kSite;
        d.index = static_cast<int>(i);
        found = true;
      }
    }
    for (const FacialRay& r : facial_rays()) {
      if (found || info.name != r.name) continue;
      const RayHit h = cast_ray(m, r.origin, normalized(r.direction));
      if (h.face < 0) continue;
      d.kind = LandmarkDefinition::Kind::kSurface;
      d.face = h.face;
      d.barycentric = h.barycentric;
      found = true;
    }
    if (found) {
      defs.push_back(d);
    } else {
      spdlog::warn("mannequin: no definition for landmark {}", info.name);
    }
  }
  return defs;
}

Template build_mannequin(const MannequinShape& shape) {
  Stopwatch watch;
  const SoupMesh soup = largest_component(polygonise_body(shape, 0.015));
  const double polygonise_ms = 1e3 * watch.lap();
  // A variant's garment adds surface: vertices in proportion, so the spacing stays (the robe's
  // tube about 200, a web about 60 per unit of reach along the arm).
  int target_vertices = 1250;
  if (shape.robe_hem_height_m > 0) target_vertices += 200;
  for (const double reach : shape.arm_web_reach) {
    target_vertices += static_cast<int>(std::lround(60 * reach));
  }
  const RemeshSurface surface{[&](Vec3 p) { return project_to_surface(shape, p); },
                              [&](Vec3 p) { return edge_length_field(shape, p); }};
  const MeshData m = remesh_isotropic(soup, target_vertices, surface);
  const double remesh_ms = 1e3 * watch.lap();

  Template t;
  t.name = "mannequin";
  t.skeleton = build_skeleton(m);
  t.mesh.positions = m.positions;
  t.mesh.faces = m.faces;
  t.mesh.normals = vertex_normals(m);
  t.mesh.skin = skin_weights(shape, m, t.skeleton);
  t.landmarks = landmark_definitions(m, t.skeleton);
  t.provenance = "scanrig make_mannequin (implicit body, marching tetrahedra, isotropic remesh)";
  t.name = shape.name();
  if (shape.robe_hem_height_m > 0) {
    t.provenance += absl::StrCat("; robe variant, hem at ", shape.robe_hem_height_m, " m");
  }
  for (int side = 0; side < 2; ++side) {
    if (shape.arm_web_reach[side] == 0) continue;
    t.provenance += absl::StrCat("; ", side == 0 ? "left" : "right", " arm web to ",
                                 shape.arm_web_reach[side], " along the arm");
  }
  // The single pelt chart (seams from the skeleton's sites, model/template.h).
  if (const StatusOr<PeltReport> uv = apply_humanoid_pelt_uv(&t); uv.ok()) {
    spdlog::debug("mannequin: pelt UV {}, stretch mean {:.3f} max {:.3f}", uv->method,
                  uv->stats.mean_stretch, uv->stats.max_stretch);
  } else {
    spdlog::warn("mannequin: no pelt UV: {}", std::string(uv.status().message()));
  }
  spdlog::debug(
      "mannequin: {} vertices, {} faces (polygonise {:.0f} ms with {} faces, remesh {:.0f} ms, "
      "rig {:.0f} ms)",
      t.mesh.vertex_count(), t.mesh.face_count(), polygonise_ms, soup.faces.size(), remesh_ms,
      1e3 * watch.seconds());
  return t;
}

}  // namespace

double mannequin_signed_distance(Vec3 p, const MannequinShape& shape) {
  return body_sdf(shape, p, nullptr);
}

Template make_mannequin() {
  // Built once per process: every caller gets a copy of the same, deterministic template.
  static const Template cached = build_mannequin(MannequinShape{});
  return cached;
}

StatusOr<Template> make_mannequin_variant(const MannequinShape& shape) {
  SCANRIG_RETURN_IF_ERROR(shape.validate());
  if (shape.plain()) return make_mannequin();
  return build_mannequin(shape);
}

std::string MannequinShape::name() const {
  std::string n = "mannequin";
  if (robe_hem_height_m > 0) n += "_robe";
  if (arm_web_reach[0] > 0) n += "_web_l";
  if (arm_web_reach[1] > 0) n += "_web_r";
  return n;
}

Status MannequinShape::validate() const {
  if (robe_hem_height_m != 0 &&
      !(robe_hem_height_m >= kMinRobeHemHeightM && robe_hem_height_m <= kMaxRobeHemHeightM)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "mannequin robe hem at ", robe_hem_height_m, " m: must be 0 (no robe) or within [",
        kMinRobeHemHeightM, ", ", kMaxRobeHemHeightM, "] m"));
  }
  for (int side = 0; side < 2; ++side) {
    const double reach = arm_web_reach[side];
    if (reach != 0 && !(reach >= kMinArmWebReach && reach <= kMaxArmWebReach)) {
      return absl::InvalidArgumentError(
          absl::StrCat("mannequin ", side == 0 ? "left" : "right", " arm web reaching ", reach,
                       " along the arm: must be 0 (no web) or within [", kMinArmWebReach, ", ",
                       kMaxArmWebReach, "] (1 elbow, 2 wrist)"));
    }
  }
  return absl::OkStatus();
}

}  // namespace scanrig
