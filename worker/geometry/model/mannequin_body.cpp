// The mannequin's implicit body (signed distance primitives, after Quilez), its sizing field and
// its polygonisation by marching tetrahedra (model/mannequin_detail.h).
#include "model/mannequin_detail.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <unordered_map>
#include <utility>
#include <vector>

#include "mesh/polygonise.h"
#include "mesh/triangle_geometry.h"

namespace scanrig::mannequin_detail {
namespace {

// ---- Signed distance primitives (Quilez) -----------------------------------------------------
double smin(double a, double b, double k) {
  const double h = std::max(k - std::abs(a - b), 0.0) / k;
  return std::min(a, b) - h * h * k * 0.25;
}
double smax(double a, double b, double k) { return -smin(-a, -b, k); }

// Ellipsoid with semi-axes r along the frame (u, v, w) (orthonormal), centred at c. The bound
// k0 (k0 - 1) / k1 is exact on the surface and a good distance estimate near it.
double sd_ellipsoid(Vec3 p, Vec3 c, Vec3 r, Vec3 u = {1, 0, 0}, Vec3 v = {0, 1, 0},
                    Vec3 w = {0, 0, 1}) {
  const Vec3 q = p - c;
  const Vec3 l{dot(q, u), dot(q, v), dot(q, w)};
  const Vec3 a{l.x / r.x, l.y / r.y, l.z / r.z};
  const Vec3 b{l.x / (r.x * r.x), l.y / (r.y * r.y), l.z / (r.z * r.z)};
  const double k0 = norm(a);
  const double k1 = norm(b);
  if (k1 < 1e-12) return -std::min({r.x, r.y, r.z});
  return k0 * (k0 - 1.0) / k1;
}

// Exact distance to a cone with spherical caps of radii ra at a and rb at b.
double sd_round_cone(Vec3 p, Vec3 a, Vec3 b, double ra, double rb) {
  const Vec3 ba = b - a;
  const double l2 = dot(ba, ba);
  const double rr = ra - rb;
  const double a2 = l2 - rr * rr;
  const double il2 = 1.0 / l2;
  const Vec3 pa = p - a;
  const double y = dot(pa, ba);
  const double z = y - l2;
  const double x2 = squared_norm(pa * l2 - ba * y);
  const double y2 = y * y * l2;
  const double z2 = z * z * l2;
  const double k = (rr > 0 ? 1.0 : (rr < 0 ? -1.0 : 0.0)) * rr * rr * x2;
  if ((z > 0 ? 1.0 : (z < 0 ? -1.0 : 0.0)) * a2 * z2 > k) return std::sqrt(x2 + z2) * il2 - rb;
  if ((y > 0 ? 1.0 : (y < 0 ? -1.0 : 0.0)) * a2 * y2 < k) return std::sqrt(x2 + y2) * il2 - ra;
  return (std::sqrt(x2 * a2 * il2) + y * rr) * il2 - ra;
}

double sd_sphere(Vec3 p, Vec3 c, double r) { return distance(p, c) - r; }

// A flat slab in the (u, w) plane with half extents (hu, hw) and a rim of radius r: the points
// within r of the rectangle (a rounded box with zero thickness along n).
double sd_rounded_slab(Vec3 p, Vec3 c, Vec3 u, Vec3 n, Vec3 w, double hu, double hw, double r) {
  const Vec3 q = p - c;
  const double x = std::max(std::abs(dot(q, u)) - hu, 0.0);
  const double z = std::max(std::abs(dot(q, w)) - hw, 0.0);
  const double y = dot(q, n);
  return std::sqrt(x * x + y * y + z * z) - r;
}

// Axis-aligned box, used to skip a limb whose smooth union cannot change the value.
struct Box {
  Vec3 lo, hi;
  double distance(Vec3 p) const {
    const double dx = std::max({lo.x - p.x, 0.0, p.x - hi.x});
    const double dy = std::max({lo.y - p.y, 0.0, p.y - hi.y});
    const double dz = std::max({lo.z - p.z, 0.0, p.z - hi.z});
    return std::sqrt(dx * dx + dy * dy + dz * dz);
  }
};

// Distance of the head (cranium, jaw, nose, lips, ears, brow; eye sockets and mouth carved).
double head_sdf(Vec3 p) {
  const Vec3 q{std::abs(p.x), p.y, p.z};  // the head is symmetric: evaluate paired parts once
  double d = sd_ellipsoid(p, {0.0, 1.655, -0.005}, {0.077, 0.095, 0.100});
  d = smin(d, sd_ellipsoid(p, {0.0, 1.585, 0.028}, {0.058, 0.058, 0.068}), 0.03);
  d = smin(d, sd_ellipsoid(p, {0.0, 1.681, 0.072}, {0.066, 0.014, 0.022}), 0.012);     // brow
  d = smin(d, sd_ellipsoid(q, {0.077, 1.645, -0.012}, {0.014, 0.030, 0.020}), 0.008);  // ears
  d = smin(d, sd_round_cone(p, {0.0, 1.650, 0.088}, {0.0, 1.607, 0.107}, 0.007, 0.0135),
           0.010);                                                                    // nose
  d = smin(d, sd_ellipsoid(p, {0.0, 1.571, 0.088}, {0.027, 0.014, 0.013}), 0.008);    // lips
  d = smax(d, -sd_sphere(q, {0.033, 1.656, 0.099}, 0.020), 0.008);                    // eye sockets
  d = smax(d, -sd_ellipsoid(p, {0.0, 1.571, 0.106}, {0.024, 0.0045, 0.012}), 0.004);  // mouth
  return d;
}

double neck_sdf(Vec3 p) {
  return sd_round_cone(p, {0.0, 1.42, -0.02}, {0.0, 1.60, -0.005}, 0.055, 0.050);
}

double torso_sdf(Vec3 p) {
  const Vec3 q{std::abs(p.x), p.y, p.z};
  double d = sd_ellipsoid(p, {0.0, 0.93, -0.01}, {0.165, 0.115, 0.110});            // pelvis
  d = smin(d, sd_ellipsoid(p, {0.0, 1.09, 0.005}, {0.140, 0.140, 0.100}), 0.06);    // abdomen
  d = smin(d, sd_ellipsoid(p, {0.0, 1.27, 0.0}, {0.160, 0.160, 0.105}), 0.06);      // chest
  d = smin(d, sd_ellipsoid(q, {0.07, 0.89, -0.055}, {0.085, 0.095, 0.070}), 0.04);  // buttocks
  d = smin(d, sd_round_cone(q, {0.0, 1.43, -0.02}, {0.165, 1.41, -0.01}, 0.075, 0.055),
           0.04);  // trapezius and shoulder girdle
  return d;
}

// The limbs of the left side in its own coordinates; the right side evaluates mirror(p).
void arm_parts(Vec3 p, double* upper, double* fore, double* hand) {
  *upper = sd_round_cone(p, kShoulderPos, kElbowPos, 0.050, 0.040);
  *fore = sd_round_cone(p, kElbowPos, kWristPos, 0.040, 0.028);
  const Vec3 u = kArmDir, n = kPalmNormal, w = kThumbSide;
  // A mitten: two slabs with rounded rims (palm, fingers), so the finger tips are blunt enough
  // for a control mesh, and a thumb.
  double h = sd_rounded_slab(p, kWristPos + 0.065 * u, u, n, w, 0.048, 0.028, 0.015);  // palm
  h = smin(h, sd_rounded_slab(p, kWristPos + 0.14 * u, u, n, w, 0.038, 0.026, 0.012),
           0.02);  // fingers
  h = smin(h,
           sd_round_cone(p, kWristPos + 0.035 * u + 0.025 * w, kWristPos + 0.08 * u + 0.075 * w,
                         0.015, 0.011),
           0.012);  // thumb
  *hand = h;
}

void leg_parts(Vec3 p, double* thigh, double* shank, double* foot) {
  double t = sd_round_cone(p, kHipPos, kKneePos, 0.085, 0.055);
  t = smin(
      t,
      sd_ellipsoid(p, kHipPos + 0.4 * (kKneePos - kHipPos) + Vec3{0, 0, 0.01}, {0.072, 0.17, 0.08}),
      0.03);  // quadriceps and hamstrings
  *thigh = t;
  double s = sd_round_cone(p, kKneePos, kAnklePos, 0.052, 0.032);
  s = smin(s, sd_ellipsoid(p, kKneePos + Vec3{0, -0.13, -0.025}, {0.05, 0.11, 0.052}),
           0.02);  // calf
  *shank = s;
  const Vec3 heel{0.10, 0.04, -0.04};
  double f = sd_round_cone(p, kAnklePos, heel, 0.035, 0.040);
  f = smin(f, sd_round_cone(p, heel, {0.108, 0.03, 0.11}, 0.040, 0.036), 0.02);
  f = smin(f, sd_ellipsoid(p, {0.113, 0.025, 0.15}, {0.042, 0.022, 0.040}), 0.015);  // toes
  f = smax(f, -p.y, 0.01);  // flat sole on the floor
  *foot = f;
}

const Box kHeadBox{{-0.13, 1.47, -0.15}, {0.13, 1.80, 0.17}};
const Box kArmBoxL{{0.10, 0.84, -0.10}, {0.86, 1.52, 0.16}};
const Box kLegBoxL{{-0.03, -0.05, -0.13}, {0.22, 1.05, 0.25}};
constexpr double kLimbBlend = 0.03;  // smooth-union radius where the limbs join the trunk
constexpr double kBoxMargin = 0.03;  // the boxes are padded by this much for the blends

// The robe variant's tube (MannequinShape): one elliptic cross-section around both legs, from
// inside the abdomen (where the smooth union hides its top) widening over the hips and thighs
// to a flat hem, as a robe or dress hangs. The widths hold the thighs and knees with a few
// centimetres of ease, so the fit moves the tube outwards onto the cloth rather than the cloth
// onto the legs. Cross-section distance: the ellipse's normalised radius times its smaller
// semi-axis (a distance estimate, exact on the axes; the remesher's projection only needs a
// consistent zero set and gradient).
constexpr double kRobeTopY = 1.02;  // inside the abdomen
constexpr double kRobeHipY = 0.86;  // full width from here down
constexpr double kRobeCentreZ = -0.01;
double robe_sdf(const MannequinShape& shape, Vec3 p) {
  if (shape.robe_hem_height_m <= 0) return std::numeric_limits<double>::infinity();
  const double hem = shape.robe_hem_height_m;
  const double up = std::clamp((p.y - kRobeHipY) / (kRobeTopY - kRobeHipY), 0.0, 1.0);
  const double down = std::clamp((kRobeHipY - p.y) / std::max(kRobeHipY - hem, 1e-3), 0.0, 1.0);
  const double rx = 0.195 + 0.015 * down - 0.055 * up * up;
  const double rz = 0.125 + 0.010 * down - 0.030 * up * up;
  const double qx = p.x / rx, qz = (p.z - kRobeCentreZ) / rz;
  const double lateral = (std::sqrt(qx * qx + qz * qz) - 1.0) * std::min(rx, rz);
  return smax(smax(lateral, p.y - kRobeTopY, 0.02), hem - p.y, 0.015);
}

// The arm-web variant's slab (MannequinShape), in the left side's coordinates: the points within
// a radius of the web's triangle, the radius tapering from the upper arm's near the shoulder to
// a little less than the arm's at the far corner, so the slab stays inside the arm it joins and
// is about as thick as the arm where a cloak wraps arm and torso together.
double arm_web_sdf(double reach, Vec3 p) {
  if (reach <= 0) return std::numeric_limits<double>::infinity();
  const ArmWeb web = arm_web(reach);
  const ClosestPointOnTriangle c = point_triangle_closest(p, web.shoulder, web.arm, web.torso);
  const double along =
      std::clamp(dot(c.point - web.shoulder, kArmDir) / web.arm_length_m, 0.0, 1.0);
  const double radius = reach > 1 ? 0.040 - 0.014 * along : 0.040 - 0.006 * along;
  return distance(p, c.point) - radius;
}

Vec3 sdf_gradient(const MannequinShape& shape, Vec3 p) {
  constexpr double h = 1e-5;
  return Vec3{body_sdf(shape, p + Vec3{h, 0, 0}, nullptr) -
                  body_sdf(shape, p - Vec3{h, 0, 0}, nullptr),
              body_sdf(shape, p + Vec3{0, h, 0}, nullptr) -
                  body_sdf(shape, p - Vec3{0, h, 0}, nullptr),
              body_sdf(shape, p + Vec3{0, 0, h}, nullptr) -
                  body_sdf(shape, p - Vec3{0, 0, h}, nullptr)} /
         (2 * h);
}

// ---- Sizing field ----------------------------------------------------------------------------
// Target edge length per part (before the global scale that sets the vertex count): fine on
// the face so the nose, eyes and mouth exist, about 8-10 edges around every limb.
double part_edge_length(int part, Vec3 p) {
  switch (part) {
    case kPartHead: {
      // Face: the front of the head below the hairline.
      const double t =
          std::clamp((p.z - 0.02) / 0.05, 0.0, 1.0) * std::clamp((1.715 - p.y) / 0.03, 0.0, 1.0);
      return 0.024 + (0.0105 - 0.024) * t * t * (3 - 2 * t);
    }
    case kPartNeck:
      return 0.028;
    case kPartTorso:
      return 0.050;
    case kPartRobe:
      return 0.045;
    case kPartWebL:
    case kPartWebR:
      return 0.035;
    default:
      break;
  }
  switch ((part - kPartUpperArmL) % kSidePartCount) {
    case 0:
      return 0.030;  // upper arm
    case 1:
      return 0.024;  // forearm
    case 2:
      return 0.016;  // hand
    case 3:
      return 0.045;  // thigh
    case 4:
      return 0.033;  // shank
    default:
      return 0.024;  // foot
  }
}

}  // namespace

ArmWeb arm_web(double reach) {
  ArmWeb web;
  web.shoulder = kShoulderPos;
  web.arm_length_m =
      std::min(reach, 1.0) * kUpperArmLength + std::max(reach - 1.0, 0.0) * kForearmLength;
  web.arm = kShoulderPos + web.arm_length_m * kArmDir;
  // Not below the pelvis's middle: a hanging forearm lies beside the hip, not the thigh.
  web.torso = {0.10, std::max(kShoulderPos.y - web.arm_length_m, 0.93), kShoulderPos.z};
  return web;
}

// The whole body. `parts`, when given, receives every part's own distance (no culling).
double body_sdf(const MannequinShape& shape, Vec3 p, PartDistances* parts) {
  const Vec3 pm = mirror(p);
  if (parts != nullptr) {
    PartDistances& q = *parts;
    q[kPartHead] = head_sdf(p);
    q[kPartNeck] = neck_sdf(p);
    q[kPartTorso] = torso_sdf(p);
    arm_parts(p, &q[kPartUpperArmL], &q[kPartForearmL], &q[kPartHandL]);
    leg_parts(p, &q[kPartThighL], &q[kPartShankL], &q[kPartFootL]);
    arm_parts(pm, &q[kPartUpperArmR], &q[kPartForearmR], &q[kPartHandR]);
    leg_parts(pm, &q[kPartThighR], &q[kPartShankR], &q[kPartFootR]);
    q[kPartRobe] = robe_sdf(shape, p);
    q[kPartWebL] = arm_web_sdf(shape.arm_web_reach[0], p);
    q[kPartWebR] = arm_web_sdf(shape.arm_web_reach[1], pm);
  }
  double d = torso_sdf(p);
  d = smin(d, neck_sdf(p), 0.03);
  if (kHeadBox.distance(p) < d + kBoxMargin) d = smin(d, head_sdf(p), 0.02);
  const auto add_arm = [&](Vec3 x) {
    if (kArmBoxL.distance(x) >= d + kBoxMargin) return;
    double u, f, h;
    arm_parts(x, &u, &f, &h);
    double a = smin(u, f, 0.02);
    a = smin(a, h, 0.015);
    d = smin(d, a, kLimbBlend);
  };
  const auto add_leg = [&](Vec3 x) {
    if (kLegBoxL.distance(x) >= d + kBoxMargin) return;
    double t, s, f;
    leg_parts(x, &t, &s, &f);
    double l = smin(t, s, 0.03);
    l = smin(l, f, 0.02);
    d = smin(d, l, kLimbBlend);
  };
  add_arm(p);
  add_arm(pm);
  add_leg(p);
  add_leg(pm);
  if (shape.robe_hem_height_m > 0) d = smin(d, robe_sdf(shape, p), kLimbBlend);
  if (shape.arm_web_reach[0] > 0) d = smin(d, arm_web_sdf(shape.arm_web_reach[0], p), kLimbBlend);
  if (shape.arm_web_reach[1] > 0) d = smin(d, arm_web_sdf(shape.arm_web_reach[1], pm), kLimbBlend);
  return d;
}

// Newton steps onto the zero level set along the gradient.
Vec3 project_to_surface(const MannequinShape& shape, Vec3 p) {
  for (int it = 0; it < 8; ++it) {
    const double d = body_sdf(shape, p, nullptr);
    if (std::abs(d) < 1e-7) break;
    const Vec3 g = sdf_gradient(shape, p);
    const double g2 = squared_norm(g);
    if (g2 < 1e-12) break;
    p -= (d / g2) * g;
  }
  return p;
}

// Blends the parts' lengths with soft-min weights of their distances, so the field is smooth
// across the joints.
double edge_length_field(const MannequinShape& shape, Vec3 p) {
  PartDistances parts;
  body_sdf(shape, p, &parts);
  const double dmin = *std::min_element(parts.begin(), parts.end());
  double sum_w = 0, sum = 0;
  for (int i = 0; i < kPartCount; ++i) {
    const double w = std::exp(-(parts[i] - dmin) / 0.015);
    sum_w += w;
    sum += w * part_edge_length(i, p);
  }
  return sum / sum_w;
}

// The body's distance sampled on a grid over the mannequin's box, polygonised by
// mesh/polygonise.h.
PolygonSoup polygonise_body(const MannequinShape& shape, double h) {
  const Vec3 lo{-0.86, -0.03, -0.17};
  const Vec3 hi{0.86, 1.78, 0.27};
  ScalarGrid grid;
  grid.origin = lo;
  grid.spacing_m = h;
  grid.nx = static_cast<int>(std::ceil((hi.x - lo.x) / h)) + 1;
  grid.ny = static_cast<int>(std::ceil((hi.y - lo.y) / h)) + 1;
  grid.nz = static_cast<int>(std::ceil((hi.z - lo.z) / h)) + 1;
  grid.values.resize(static_cast<size_t>(grid.nx) * grid.ny * grid.nz);
  for (int k = 0; k < grid.nz; ++k) {
    for (int j = 0; j < grid.ny; ++j) {
      for (int i = 0; i < grid.nx; ++i) {
        grid.values[grid.index(i, j, k)] = static_cast<float>(
            body_sdf(shape, Vec3{lo.x + i * h, lo.y + j * h, lo.z + k * h}, nullptr));
      }
    }
  }
  return marching_tetrahedra(grid);
}

}  // namespace scanrig::mannequin_detail
