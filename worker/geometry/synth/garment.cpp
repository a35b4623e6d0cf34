#include "synth/garment.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"
#include "mesh/measure.h"
#include "mesh/normals.h"
#include "mesh/primitives.h"
#include "model/kinematics.h"
#include "synth/synth_internal.h"

namespace scanrig {
namespace {

using namespace synth_internal;  // NOLINT(google-build-using-namespace): the module's own helpers

// Where the posed body is and which way it faces.
struct BodyFrame {
  std::array<Vec3, kJointCount> joint;
  Vec3 up{0, 1, 0};
  Vec3 left, forward;  // horizontal
  double floor_y = 0;
};

BodyFrame body_frame(const Skeleton& sk, const Pose& pose, const TriangleMesh& body) {
  const SkeletonState state = forward_kinematics(sk, pose);
  BodyFrame f;
  for (int j = 0; j < kJointCount; ++j) f.joint[j] = state.joint_world[j].translation;
  Vec3 l = f.joint[kLHip] - f.joint[kRHip];
  l.y = 0;
  f.left = normalized(l);
  f.forward = normalized(cross(f.left, f.up));
  f.floor_y = 1e300;
  for (const Vec3& p : body.positions) f.floor_y = std::min(f.floor_y, p.y);
  return f;
}

Vec3 horizontal(Vec3 v) { return {v.x, 0, v.z}; }

// A sheet hung along a straight axis (see garment.h). Rings are perpendicular to `axis` at
// s in [0, length] from `origin`; the angle theta runs from `u` towards `v`.
struct Drape {
  Vec3 origin, axis, u, v;
  double length = 0;
  double theta_begin = 0, theta_end = 2 * kPi;
  double ease_top_m = 0.005, ease_bottom_m = 0.03;
  double fold_bottom_m = 0.01;  // fold depth at the hem (0 at the top)
  int fold_count = 10;
  double fold_phase = 0, fold_wobble_phase = 0;
  double reach_m = 0.5;  // body vertices farther from the axis are not enclosed
  // Only body faces facing away from the axis are hidden (a cape: the gap between the arm and
  // the torso stays visible from the front).
  bool hide_outward_only = false;
  std::vector<uint8_t> encloses;  // per body vertex
  int bone = kRoot;               // the garment's vertices follow this bone rigidly

  // Shape (shape_drape): rings x samples radii.
  int rings = 0, samples = 0;
  std::vector<double> radius;

  bool closed() const { return theta_end - theta_begin >= 2 * kPi - 1e-9; }
  double span() const { return closed() ? 2 * kPi : theta_end - theta_begin; }
  int columns() const { return closed() ? samples : samples + 1; }  // distinct angles
  double ring_step() const { return length / (rings - 1); }
  double angle_step() const { return span() / samples; }
  double theta(int j) const { return theta_begin + j * angle_step(); }
  double& r(int k, int j) { return radius[static_cast<size_t>(k) * columns() + j]; }
  double r(int k, int j) const { return radius[static_cast<size_t>(k) * columns() + j]; }

  // The local angle of a point in [theta_begin, theta_begin + 2 pi).
  double local_angle(Vec3 q) const {
    double t = std::atan2(dot(q, v), dot(q, u));
    while (t < theta_begin) t += 2 * kPi;
    while (t >= theta_begin + 2 * kPi) t -= 2 * kPi;
    return t;
  }

  // The drape's radius at (s, theta) by bilinear interpolation; -1 outside it.
  double radius_at(double s, double t) const {
    if (s < 0 || s > length || t > theta_begin + span()) return -1;
    const double kf = std::clamp(s / ring_step(), 0.0, rings - 1.0);
    const double jf = (t - theta_begin) / angle_step();
    const int k0 = std::min(static_cast<int>(kf), rings - 2);
    const int j0 = std::clamp(static_cast<int>(jf), 0, samples - 1);
    const int j1 = closed() ? (j0 + 1) % samples : j0 + 1;
    const double a = kf - k0, b = std::clamp(jf - j0, 0.0, 1.0);
    return (1 - a) * ((1 - b) * r(k0, j0) + b * r(k0, j1)) +
           a * ((1 - b) * r(k0 + 1, j0) + b * r(k0 + 1, j1));
  }
};

// The cross-sections: support function of the enclosed vertices per ring, smoothed over a few
// centimetres without ever going below it, plus ease, never narrowing downwards, plus folds.
void shape_drape(Drape& d, const TriangleMesh& body, double spacing) {
  struct Local {
    double s, theta, rho;
  };
  std::vector<Local> points;
  double rho_max = 0;
  const double band = std::max(1.5 * spacing, 0.01);
  for (int32_t i = 0; i < body.vertex_count(); ++i) {
    if (!d.encloses[i]) continue;
    const Vec3 q = body.positions[i] - d.origin;
    const double s = dot(q, d.axis);
    if (s < -band || s > d.length + band) continue;
    const double x = dot(q, d.u), y = dot(q, d.v);
    const double rho = std::hypot(x, y);
    if (rho > d.reach_m) continue;
    points.push_back({s, std::atan2(y, x), rho});
    rho_max = std::max(rho_max, rho);
  }
  const double outer = rho_max + d.ease_bottom_m + d.fold_bottom_m;
  d.samples = std::clamp(static_cast<int>(std::ceil(d.span() * outer / spacing)), 24, 4096);
  d.rings = std::clamp(static_cast<int>(std::ceil(d.length / spacing)) + 1, 2, 4096);
  const int J = d.columns();
  std::vector<double> support(static_cast<size_t>(d.rings) * J, 0.0);
  const double step = d.ring_step();
  for (const Local& p : points) {
    const int k0 = std::max(0, static_cast<int>(std::ceil((p.s - band) / step)));
    const int k1 = std::min(d.rings - 1, static_cast<int>(std::floor((p.s + band) / step)));
    for (int j = 0; j < J; ++j) {
      const double c = std::cos(d.theta(j) - p.theta);
      if (c <= 0) continue;
      for (int k = k0; k <= k1; ++k) {
        double& h = support[static_cast<size_t>(k) * J + j];
        h = std::max(h, p.rho * c);
      }
    }
  }
  // Max over a window, then the mean over the same window: every sample's mean includes a
  // window that contains it, so the result never drops below the support.
  const int w =
      std::max(1, static_cast<int>(std::ceil(0.03 / (d.angle_step() * std::max(outer, 0.05)))));
  auto at = [&](const std::vector<double>& a, int k, int j) {
    j = d.closed() ? ((j % J) + J) % J : std::clamp(j, 0, J - 1);
    return a[static_cast<size_t>(k) * J + j];
  };
  std::vector<double> widened(support.size());
  for (int k = 0; k < d.rings; ++k) {
    for (int j = 0; j < J; ++j) {
      double m = 0;
      for (int o = -w; o <= w; ++o) m = std::max(m, at(support, k, j + o));
      widened[static_cast<size_t>(k) * J + j] = m;
    }
  }
  d.radius.assign(support.size(), 0.0);
  for (int k = 0; k < d.rings; ++k) {
    const double t = static_cast<double>(k) / (d.rings - 1);
    const double ease = d.ease_top_m + t * (d.ease_bottom_m - d.ease_top_m);
    for (int j = 0; j < J; ++j) {
      double mean = 0;
      for (int o = -w; o <= w; ++o) mean += at(widened, k, j + o);
      double r = mean / (2 * w + 1) + ease;
      if (k > 0) r = std::max(r, d.r(k - 1, j));  // hangs: never narrower than above
      d.r(k, j) = r;
    }
  }
  // Folds only add to the radius.
  for (int k = 0; k < d.rings; ++k) {
    const double s = k * step;
    const double depth = d.fold_bottom_m * s / d.length;
    for (int j = 0; j < J; ++j) {
      const double phase = d.fold_count * d.theta(j) + d.fold_phase +
                           0.8 * std::sin(2 * kPi * s / 0.35 + d.fold_wobble_phase);
      d.r(k, j) += depth * 0.5 * (1 + std::sin(phase));
    }
  }
}

Vec3 drape_point(const Drape& d, int k, int j) {
  const double t = d.theta(j);
  return d.origin + (k * d.ring_step()) * d.axis +
         d.r(k, j) * (std::cos(t) * d.u + std::sin(t) * d.v);
}

// Appends the drape's sheet to `out`, facing away from the axis.
void append_drape(const Drape& d, TriangleMesh* out) {
  const int32_t base = out->vertex_count();
  const int J = d.columns();
  for (int k = 0; k < d.rings; ++k) {
    for (int j = 0; j < J; ++j) out->positions.push_back(drape_point(d, k, j));
  }
  SkinInfluences skin;
  skin.bone[0] = d.bone;
  skin.weight[0] = 1;
  out->skin.resize(out->positions.size(), skin);
  const size_t first_face = out->faces.size();
  auto id = [&](int k, int j) { return base + k * J + (d.closed() ? j % J : j); };
  for (int k = 0; k + 1 < d.rings; ++k) {
    for (int j = 0; j < d.samples; ++j) {
      const int32_t a = id(k, j), b = id(k, j + 1), c = id(k + 1, j + 1), e = id(k + 1, j);
      out->faces.push_back({a, b, c});
      out->faces.push_back({a, c, e});
    }
  }
  // Orientation: the sheet faces away from its axis.
  double outward = 0;
  for (size_t f = first_face; f < out->faces.size(); ++f) {
    const Face& t = out->faces[f];
    const Vec3 p0 = out->positions[t[0]], p1 = out->positions[t[1]], p2 = out->positions[t[2]];
    const Vec3 c = (p0 + p1 + p2) / 3.0;
    const Vec3 q = c - d.origin;
    const Vec3 radial = q - dot(q, d.axis) * d.axis;
    outward += dot(cross(p1 - p0, p2 - p0), radial);
  }
  if (outward < 0) {
    for (size_t f = first_face; f < out->faces.size(); ++f)
      std::swap(out->faces[f][1], out->faces[f][2]);
  }
}

// Whether body point p (with unit normal n) is hidden by the drape.
bool under_drape(const Drape& d, Vec3 p, Vec3 n) {
  const Vec3 q = p - d.origin;
  const double s = dot(q, d.axis);
  if (s < 0 || s > d.length) return false;
  const Vec3 radial = q - s * d.axis;
  const double rho = norm(radial);
  const double r = d.radius_at(s, d.local_angle(q));
  if (!(rho < r)) return false;
  if (d.hide_outward_only && !(rho > 0 && dot(n, radial) > 0.2 * rho)) return false;
  return true;
}

std::vector<uint8_t> vertices_on(const TriangleMesh& body, std::initializer_list<int> bones) {
  std::vector<uint8_t> out(body.positions.size(), 0);
  for (size_t i = 0; i < out.size(); ++i) {
    const int b = dominant_bone(body.skin[i]);
    out[i] = std::find(bones.begin(), bones.end(), b) != bones.end();
  }
  return out;
}

Vec3 perpendicular(Vec3 a, Vec3 hint) {
  Vec3 p = hint - dot(hint, a) * a;
  if (squared_norm(p) < 1e-12) p = cross(a, Vec3{1, 0, 0});
  return normalized(p);
}

std::vector<Drape> garment_drapes(GarmentKind kind, const BodyFrame& f, const TriangleMesh& body,
                                  Rng& rng) {
  std::vector<Drape> out;
  const Vec3 hips = 0.5 * (f.joint[kLHip] + f.joint[kRHip]);
  const double waist_y = f.joint[kRoot].y + 0.5 * (f.joint[kVl1].y - f.joint[kRoot].y);
  const double knee_y = 0.5 * (f.joint[kLKnee].y + f.joint[kRKnee].y);
  const double ankle_y = 0.5 * (f.joint[kLAnkle].y + f.joint[kRAnkle].y);
  auto vertical = [&](Vec3 top, double bottom_y) {
    Drape d;
    d.origin = {top.x, top.y, top.z};
    d.axis = {0, -1, 0};
    d.u = f.forward;
    d.v = f.left;
    d.length = top.y - bottom_y;
    return d;
  };
  auto random_folds = [&](Drape& d) {
    d.fold_count = 8 + static_cast<int>(rng.index(7));
    d.fold_phase = rng.uniform(0, 2 * kPi);
    d.fold_wobble_phase = rng.uniform(0, 2 * kPi);
  };
  switch (kind) {
    case GarmentKind::kNone:
      break;
    case GarmentKind::kSkirt:
    case GarmentKind::kRobe: {
      const bool robe = kind == GarmentKind::kRobe;
      Drape d = vertical({hips.x, waist_y, hips.z}, robe ? ankle_y + 0.04 : knee_y - 0.03);
      d.encloses = vertices_on(body, {kRoot, kVl1, kLHip, kRHip, kLKnee, kRKnee});
      d.ease_top_m = 0.005;
      d.ease_bottom_m = robe ? 0.07 : 0.04;
      d.fold_bottom_m = robe ? 0.025 : 0.015;
      d.reach_m = 0.45;
      d.bone = kRoot;
      random_folds(d);
      out.push_back(std::move(d));
      break;
    }
    case GarmentKind::kCape: {
      // From the shoulders to below the hips, around the back and over the left arm: theta 0
      // is forward, pi/2 the subject's left.
      const Vec3 chest = f.joint[kVl1];
      const double top_y = 0.5 * (f.joint[kLShoulder].y + f.joint[kRShoulder].y) + 0.02;
      Drape d = vertical({chest.x, top_y, chest.z}, f.joint[kRoot].y - 0.12);
      d.theta_begin = 40 * kPi / 180;
      d.theta_end = 215 * kPi / 180;
      d.encloses = vertices_on(body, {kRoot, kVl1, kLSternoclavicular, kRSternoclavicular,
                                      kLShoulder, kLElbow, kLWrist});
      d.ease_top_m = 0.008;
      d.ease_bottom_m = 0.03;
      d.fold_bottom_m = 0.012;
      d.reach_m = 0.6;
      d.hide_outward_only = true;
      d.bone = kVl1;
      random_folds(d);
      out.push_back(std::move(d));
      break;
    }
    case GarmentKind::kSleeves: {
      for (const auto& [shoulder, elbow] :
           {std::pair{kLShoulder, kLElbow}, std::pair{kRShoulder, kRElbow}}) {
        const Vec3 s = f.joint[shoulder], e = f.joint[elbow];
        const double len = norm(e - s);
        Drape d;
        d.axis = normalized(e - s);
        d.origin = s + 0.18 * len * d.axis;
        d.length = 0.82 * len;
        d.u = perpendicular(d.axis, f.forward);
        d.v = cross(d.axis, d.u);
        d.encloses = vertices_on(body, {shoulder, elbow});
        d.ease_top_m = 0.01;
        d.ease_bottom_m = 0.04;
        d.fold_bottom_m = 0.008;
        d.reach_m = 0.15;
        d.bone = shoulder;
        random_folds(d);
        out.push_back(std::move(d));
      }
      break;
    }
  }
  return out;
}

// ---- Props -----------------------------------------------------------------------------------
struct Prop {
  TriangleMesh mesh;
  // Inside test in the prop's frame: an ellipsoid (semi-axes) or a capsule (segment, radius).
  bool capsule = false;
  Vec3 centre, axes[3];
  double semi[3] = {0, 0, 0};
  Vec3 a, b;  // capsule segment
  double radius = 0;
  bool contains(Vec3 p) const {
    if (capsule) {
      const Vec3 ab = b - a;
      const double t = std::clamp(dot(p - a, ab) / dot(ab, ab), 0.0, 1.0);
      return norm(p - (a + t * ab)) < radius;
    }
    double q = 0;
    for (int k = 0; k < 3; ++k) {
      const double x = dot(p - centre, axes[k]) / semi[k];
      q += x * x;
    }
    return q < 1;
  }
};

// An ellipsoid: an icosphere mapped by a right-handed frame (which keeps its orientation).
Prop ellipsoid(Vec3 centre, Vec3 x, Vec3 y, double sx, double sy, double sz, double spacing) {
  Prop p;
  p.centre = centre;
  p.axes[0] = normalized(x);
  p.axes[1] = normalized(y - dot(y, p.axes[0]) * p.axes[0]);
  p.axes[2] = cross(p.axes[0], p.axes[1]);
  p.semi[0] = sx;
  p.semi[1] = sy;
  p.semi[2] = sz;
  const double largest = std::max({sx, sy, sz});
  const int level =
      std::clamp(static_cast<int>(std::lround(std::log2(1.1 * largest / spacing))), 2, 5);
  p.mesh = icosphere(level, 1.0);
  for (Vec3& v : p.mesh.positions) {
    v = centre + (sx * v.x) * p.axes[0] + (sy * v.y) * p.axes[1] + (sz * v.z) * p.axes[2];
  }
  return p;
}

Prop make_prop(PropKind kind, const BodyFrame& f, double spacing) {
  const Vec3 body_axis = f.joint[kRoot];
  auto grip = [&](int elbow, int wrist) {
    return f.joint[wrist] + 0.07 * normalized(f.joint[wrist] - f.joint[elbow]);
  };
  auto outward = [&](Vec3 p) {
    const Vec3 o = horizontal(p - body_axis);
    return squared_norm(o) > 1e-12 ? normalized(o) : f.left;
  };
  Prop p;
  switch (kind) {
    case PropKind::kNone:
      break;
    case PropKind::kStaff: {
      const Vec3 g = grip(kRElbow, kRWrist);
      p.capsule = true;
      p.radius = 0.015;
      const double bottom = f.floor_y + 0.03, top = g.y + 0.5;
      p.a = {g.x, bottom + p.radius, g.z};
      p.b = {g.x, top - p.radius, g.z};
      const double cylinder = top - bottom - 2 * p.radius;
      const int segments =
          std::clamp(static_cast<int>(std::ceil(2 * kPi * p.radius / spacing)), 12, 64);
      const int rings = std::clamp(static_cast<int>(std::ceil(cylinder / spacing)), 1, 600);
      p.mesh = capsule(p.radius, cylinder, segments, 4, rings);
      const Vec3 mid = 0.5 * (p.a + p.b);
      for (Vec3& v : p.mesh.positions) v += mid;
      break;
    }
    case PropKind::kShield: {
      const Vec3 forearm = f.joint[kLWrist] - f.joint[kLElbow];
      const Vec3 mid = 0.5 * (f.joint[kLElbow] + f.joint[kLWrist]);
      const Vec3 out = outward(mid);
      p = ellipsoid(mid + 0.09 * out, out, forearm, 0.025, 0.24, 0.24, spacing);
      break;
    }
    case PropKind::kBag: {
      const Vec3 g = grip(kRElbow, kRWrist);
      const Vec3 out = outward(g);
      p = ellipsoid(g + Vec3{0, -0.17, 0} + 0.05 * out, out, f.forward, 0.07, 0.13, 0.15, spacing);
      break;
    }
  }
  return p;
}

}  // namespace

namespace {

constexpr std::string_view kGarmentNames[] = {"none", "skirt", "robe", "cape", "sleeves"};
constexpr std::string_view kPropNames[] = {"none", "staff", "shield", "bag"};

// The enum value named `name` in `names`, or InvalidArgument listing them.
template <class Kind, size_t N>
StatusOr<Kind> parse_name(std::string_view name, const std::string_view (&names)[N],
                          const char* what) {
  std::string choices;
  for (size_t k = 0; k < N; ++k) {
    if (name == names[k]) return static_cast<Kind>(k);
    choices += (k ? ", " : "") + std::string(names[k]);
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown ", what, " '", std::string(name), "' (", choices, ")"));
}

}  // namespace

std::string_view garment_name(GarmentKind kind) { return kGarmentNames[static_cast<int>(kind)]; }

std::string_view prop_name(PropKind kind) { return kPropNames[static_cast<int>(kind)]; }

StatusOr<GarmentKind> parse_garment(std::string_view name) {
  return parse_name<GarmentKind>(name, kGarmentNames, "garment");
}

StatusOr<PropKind> parse_prop(std::string_view name) {
  return parse_name<PropKind>(name, kPropNames, "prop");
}

Dressing dress_body(const Skeleton& skeleton, const Pose& pose, const TriangleMesh& body,
                    GarmentKind garment, PropKind prop, uint64_t seed) {
  Dressing out;
  out.hidden_body_faces.assign(body.faces.size(), 0);
  if (garment == GarmentKind::kNone && prop == PropKind::kNone) return out;
  Rng rng(seed, kGarmentStream);
  const BodyFrame frame = body_frame(skeleton, pose, body);
  const double spacing = mean_edge_length(body);
  const std::vector<Vec3> normals =
      body.has_normals() ? body.normals : area_weighted_vertex_normals(body);

  std::vector<Drape> drapes = garment_drapes(garment, frame, body, rng);
  for (Drape& d : drapes) {
    shape_drape(d, body, spacing);
    append_drape(d, &out.garment);
  }
  const Prop p = make_prop(prop, frame, spacing);
  out.prop = p.mesh;
  if (!out.prop.positions.empty()) {
    SkinInfluences skin;
    skin.bone[0] = prop == PropKind::kShield ? kLElbow : kRWrist;
    skin.weight[0] = 1;
    out.prop.skin.assign(out.prop.positions.size(), skin);
  }
  // A body face is hidden when all its corners are under one drape or inside the prop.
  for (int32_t fi = 0; fi < body.face_count(); ++fi) {
    const Face& t = body.faces[fi];
    bool hidden = false;
    for (const Drape& d : drapes) {
      hidden = hidden || (under_drape(d, body.positions[t[0]], normals[t[0]]) &&
                          under_drape(d, body.positions[t[1]], normals[t[1]]) &&
                          under_drape(d, body.positions[t[2]], normals[t[2]]));
    }
    if (!out.prop.positions.empty()) {
      hidden = hidden || (p.contains(body.positions[t[0]]) && p.contains(body.positions[t[1]]) &&
                          p.contains(body.positions[t[2]]));
    }
    out.hidden_body_faces[fi] = hidden;
  }
  return out;
}

}  // namespace scanrig
