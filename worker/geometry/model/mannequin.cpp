#include "model/mannequin.h"

#include <spdlog/spdlog.h>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <mutex>
#include <numeric>
#include <optional>
#include <unordered_map>
#include <utility>
#include <vector>

#include "model/landmarks.h"

namespace scanrig {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double deg(double d) { return d * kPi / 180.0; }

// ---- Anatomy (left side; the right side mirrors x) -------------------------------------------
// Proportions after Drillis & Contini for a 1.75 m adult.
constexpr double kArmDown = deg(40.0);  // A-pose: arms 40 degrees below horizontal
const Vec3 kArmDir{std::cos(kArmDown), -std::sin(kArmDown), 0.0};
// Palm normal (out of the palm): down and towards the body; thumbs point forward (+Z).
const Vec3 kPalmNormal{-std::sin(kArmDown), -std::cos(kArmDown), 0.0};
const Vec3 kThumbSide{0.0, 0.0, 1.0};

constexpr Vec3 kRootPos{0.0, 0.97, 0.0};
constexpr Vec3 kVl1Pos{0.0, 1.12, -0.03};
constexpr Vec3 kSkullbasePos{0.0, 1.56, -0.015};
constexpr Vec3 kScPos{0.025, 1.44, 0.035};
constexpr Vec3 kShoulderPos{0.185, 1.425, -0.01};
constexpr double kUpperArmLength = 0.29;
constexpr double kForearmLength = 0.25;
const Vec3 kElbowPos = kShoulderPos + kUpperArmLength * kArmDir;
const Vec3 kWristPos = kElbowPos + kForearmLength * kArmDir;
constexpr Vec3 kHipPos{0.09, 0.91, 0.0};
constexpr Vec3 kKneePos{0.095, 0.495, 0.01};
constexpr Vec3 kAnklePos{0.10, 0.08, -0.015};

Vec3 mirror(Vec3 p) { return {-p.x, p.y, p.z}; }
// A rotation axis (a pseudovector) mirrored so that the same angle means the mirrored motion:
// M exp([w]x) M = exp([-M w]x) for the reflection M = diag(-1, 1, 1).
Vec3 mirror_axis(Vec3 a) { return {a.x, -a.y, -a.z}; }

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

// ---- Body parts ------------------------------------------------------------------------------
// Parts label the surface for skin weights and set the remesher's edge length.
enum Part : int {
  kPartHead = 0,
  kPartNeck,
  kPartTorso,
  kPartUpperArmL,
  kPartForearmL,
  kPartHandL,
  kPartThighL,
  kPartShankL,
  kPartFootL,
  kPartUpperArmR,
  kPartForearmR,
  kPartHandR,
  kPartThighR,
  kPartShankR,
  kPartFootR,
  kPartCount
};
constexpr int kSidePartCount = 6;  // upper arm .. foot

using PartDistances = std::array<double, kPartCount>;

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

// The whole body. `parts`, when given, receives every part's own distance (no culling).
double body_sdf(Vec3 p, PartDistances* parts) {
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
  return d;
}

Vec3 sdf_gradient(Vec3 p) {
  constexpr double h = 1e-5;
  return Vec3{body_sdf(p + Vec3{h, 0, 0}, nullptr) - body_sdf(p - Vec3{h, 0, 0}, nullptr),
              body_sdf(p + Vec3{0, h, 0}, nullptr) - body_sdf(p - Vec3{0, h, 0}, nullptr),
              body_sdf(p + Vec3{0, 0, h}, nullptr) - body_sdf(p - Vec3{0, 0, h}, nullptr)} /
         (2 * h);
}

// Newton steps onto the zero level set along the gradient.
Vec3 project_to_surface(Vec3 p) {
  for (int it = 0; it < 8; ++it) {
    const double d = body_sdf(p, nullptr);
    if (std::abs(d) < 1e-7) break;
    const Vec3 g = sdf_gradient(p);
    const double g2 = squared_norm(g);
    if (g2 < 1e-12) break;
    p -= (d / g2) * g;
  }
  return p;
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

// Blends the parts' lengths with soft-min weights of their distances, so the field is smooth
// across the joints.
double edge_length_field(Vec3 p) {
  PartDistances parts;
  body_sdf(p, &parts);
  const double dmin = *std::min_element(parts.begin(), parts.end());
  double sum_w = 0, sum = 0;
  for (int i = 0; i < kPartCount; ++i) {
    const double w = std::exp(-(parts[i] - dmin) / 0.015);
    sum_w += w;
    sum += w * part_edge_length(i, p);
  }
  return sum / sum_w;
}

// ---- Marching tetrahedra ---------------------------------------------------------------------
struct SoupMesh {
  std::vector<Vec3> positions;
  std::vector<Face> faces;
};

// The zero set of the piecewise-linear interpolant of body_sdf on the Kuhn (6-tetrahedra per
// cube) triangulation of a regular grid: closed and 2-manifold since no sample is exactly 0.
SoupMesh marching_tetrahedra(double h) {
  const Vec3 lo{-0.86, -0.03, -0.17};
  const Vec3 hi{0.86, 1.78, 0.27};
  const int nx = static_cast<int>(std::ceil((hi.x - lo.x) / h)) + 1;
  const int ny = static_cast<int>(std::ceil((hi.y - lo.y) / h)) + 1;
  const int nz = static_cast<int>(std::ceil((hi.z - lo.z) / h)) + 1;
  const auto index = [&](int i, int j, int k) -> int64_t {
    return (static_cast<int64_t>(k) * ny + j) * nx + i;
  };
  const auto point = [&](int64_t id) {
    const int i = static_cast<int>(id % nx);
    const int j = static_cast<int>((id / nx) % ny);
    const int k = static_cast<int>(id / (static_cast<int64_t>(nx) * ny));
    return Vec3{lo.x + i * h, lo.y + j * h, lo.z + k * h};
  };
  std::vector<float> value(static_cast<size_t>(nx) * ny * nz);
  for (int k = 0; k < nz; ++k) {
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        double v = body_sdf(Vec3{lo.x + i * h, lo.y + j * h, lo.z + k * h}, nullptr);
        // No sample exactly on the surface: the isosurface then stays a manifold.
        if (std::abs(v) < 1e-9) v = 1e-9;
        value[index(i, j, k)] = static_cast<float>(v);
      }
    }
  }
  SoupMesh out;
  std::unordered_map<int64_t, int32_t> edge_vertex;
  const int64_t n_points = static_cast<int64_t>(nx) * ny * nz;
  const auto vertex_on = [&](int64_t a, int64_t b) {
    if (a > b) std::swap(a, b);
    const int64_t key = a * n_points + b;
    auto [it, inserted] = edge_vertex.try_emplace(key, static_cast<int32_t>(out.positions.size()));
    if (inserted) {
      const double fa = value[a], fb = value[b];
      const double t = fa / (fa - fb);
      out.positions.push_back(point(a) + t * (point(b) - point(a)));
    }
    return it->second;
  };
  static constexpr int kTets[6][4] = {{0, 1, 3, 7}, {0, 3, 2, 7}, {0, 2, 6, 7},
                                      {0, 6, 4, 7}, {0, 4, 5, 7}, {0, 5, 1, 7}};
  // Emits the triangle on edges (a0,b0), (a1,b1), (a2,b2), oriented so its normal points to the
  // outside corner `o`. The orientation is decided on the edge midpoints, where the triangle
  // is never degenerate, so it does not depend on where the vertices sit on their edges.
  const auto emit = [&](std::array<std::pair<int64_t, int64_t>, 3> e, int64_t o) {
    std::array<Vec3, 3> m;
    for (int c = 0; c < 3; ++c) m[c] = 0.5 * (point(e[c].first) + point(e[c].second));
    if (dot(cross(m[1] - m[0], m[2] - m[0]), point(o) - m[0]) < 0) std::swap(e[1], e[2]);
    out.faces.push_back({vertex_on(e[0].first, e[0].second), vertex_on(e[1].first, e[1].second),
                         vertex_on(e[2].first, e[2].second)});
  };
  for (int k = 0; k + 1 < nz; ++k) {
    for (int j = 0; j + 1 < ny; ++j) {
      for (int i = 0; i + 1 < nx; ++i) {
        std::array<int64_t, 8> corner;
        bool any_in = false, any_out = false;
        for (int c = 0; c < 8; ++c) {
          corner[c] = index(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
          (value[corner[c]] < 0 ? any_in : any_out) = true;
        }
        if (!any_in || !any_out) continue;
        for (const auto& tet : kTets) {
          std::array<int64_t, 4> in, outc;
          int n_in = 0, n_out = 0;
          for (int c = 0; c < 4; ++c) {
            const int64_t v = corner[tet[c]];
            if (value[v] < 0) {
              in[n_in++] = v;
            } else {
              outc[n_out++] = v;
            }
          }
          if (n_in == 0 || n_out == 0) continue;
          if (n_in == 1) {
            emit({{{in[0], outc[0]}, {in[0], outc[1]}, {in[0], outc[2]}}}, outc[0]);
          } else if (n_in == 3) {
            emit({{{outc[0], in[0]}, {outc[0], in[1]}, {outc[0], in[2]}}}, outc[0]);
          } else {
            // Quad on edges (a,c) (a,d) (b,d) (b,c) for inside a, b and outside c, d.
            const int64_t a = in[0], b = in[1], c = outc[0], d = outc[1];
            emit({{{a, c}, {a, d}, {b, d}}}, c);
            emit({{{a, c}, {b, d}, {b, c}}}, c);
          }
        }
      }
    }
  }
  return out;
}

// Keeps the faces of the largest vertex-connected component and drops unused vertices.
SoupMesh largest_component(const SoupMesh& in) {
  std::vector<int32_t> parent(in.positions.size());
  std::iota(parent.begin(), parent.end(), 0);
  const auto find = [&](int32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const Face& f : in.faces) {
    for (int c = 1; c < 3; ++c) {
      const int32_t a = find(f[0]), b = find(f[c]);
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
  }
  std::unordered_map<int32_t, int64_t> count;
  for (const Face& f : in.faces) ++count[find(f[0])];
  int32_t best = -1;
  int64_t best_count = -1;
  for (const Face& f : in.faces) {  // face order: deterministic tie-break
    const int32_t r = find(f[0]);
    if (count[r] > best_count) {
      best_count = count[r];
      best = r;
    }
  }
  SoupMesh out;
  std::vector<int32_t> remap(in.positions.size(), -1);
  for (const Face& f : in.faces) {
    if (find(f[0]) != best) continue;
    Face g;
    for (int c = 0; c < 3; ++c) {
      if (remap[f[c]] < 0) {
        remap[f[c]] = static_cast<int32_t>(out.positions.size());
        out.positions.push_back(in.positions[f[c]]);
      }
      g[c] = remap[f[c]];
    }
    out.faces.push_back(g);
  }
  return out;
}

// ---- Isotropic remeshing on OpenMesh ---------------------------------------------------------
struct RemeshTraits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
  VertexAttributes(OpenMesh::Attributes::Status | OpenMesh::Attributes::Normal);
  EdgeAttributes(OpenMesh::Attributes::Status);
  HalfedgeAttributes(OpenMesh::Attributes::PrevHalfedge);
  FaceAttributes(OpenMesh::Attributes::Status | OpenMesh::Attributes::Normal);
};
using OMesh = OpenMesh::TriMesh_ArrayKernelT<RemeshTraits>;

Vec3 to_vec(const OpenMesh::Vec3d& p) { return {p[0], p[1], p[2]}; }
OpenMesh::Vec3d to_om(Vec3 p) { return {p.x, p.y, p.z}; }

class Remesher {
 public:
  Remesher(OMesh* mesh, double scale) : mesh_(*mesh), scale_(scale) {
    mesh_.add_property(size_);
    update_sizes();
  }

  double target(Vec3 p) const { return scale_ * edge_length_field(p); }
  // The edge's target length: the mean of its ends' cached sizes (the field is smooth, and
  // evaluating it costs every part's distance).
  double target(OMesh::VertexHandle a, OMesh::VertexHandle b) const {
    return 0.5 * (mesh_.property(size_, a) + mesh_.property(size_, b));
  }
  void update_sizes() {
    for (const auto v : mesh_.vertices()) mesh_.property(size_, v) = target(pos(v));
  }
  Vec3 pos(OMesh::VertexHandle v) const { return to_vec(mesh_.point(v)); }

  void split_long_edges() {
    for (size_t i = 0; i < mesh_.n_edges(); ++i) {
      const OMesh::EdgeHandle e(static_cast<int>(i));
      if (mesh_.status(e).deleted()) continue;
      const auto h = mesh_.halfedge_handle(e, 0);
      const auto a = mesh_.from_vertex_handle(h), b = mesh_.to_vertex_handle(h);
      if (distance(pos(a), pos(b)) > 4.0 / 3.0 * target(a, b)) {
        const Vec3 m = project_to_surface(0.5 * (pos(a) + pos(b)));
        const auto v = mesh_.split(e, to_om(m));
        mesh_.property(size_, v) = target(m);
      }
    }
  }

  void collapse_short_edges() {
    for (size_t i = 0; i < mesh_.n_edges(); ++i) {
      const OMesh::EdgeHandle e(static_cast<int>(i));
      if (mesh_.status(e).deleted()) continue;
      for (int side = 0; side < 2; ++side) {
        const auto h = mesh_.halfedge_handle(e, side);
        const auto v0 = mesh_.from_vertex_handle(h), v1 = mesh_.to_vertex_handle(h);
        const double len = distance(pos(v0), pos(v1));
        const double t = target(v0, v1);
        if (len >= 0.8 * t) break;
        if (!mesh_.is_collapse_ok(h) || !collapse_keeps_shape(h, t)) continue;
        mesh_.collapse(h);
        break;
      }
    }
    mesh_.garbage_collection();
  }

  void equalize_valences() {
    for (size_t i = 0; i < mesh_.n_edges(); ++i) {
      const OMesh::EdgeHandle e(static_cast<int>(i));
      if (mesh_.status(e).deleted() || mesh_.is_boundary(e)) continue;
      const auto h0 = mesh_.halfedge_handle(e, 0), h1 = mesh_.halfedge_handle(e, 1);
      const auto a = mesh_.to_vertex_handle(h0), b = mesh_.to_vertex_handle(h1);
      const auto c = mesh_.to_vertex_handle(mesh_.next_halfedge_handle(h0));
      const auto d = mesh_.to_vertex_handle(mesh_.next_halfedge_handle(h1));
      const auto dev = [](int v) { return std::abs(v - 6); };
      const int va = static_cast<int>(mesh_.valence(a)), vb = static_cast<int>(mesh_.valence(b));
      const int vc = static_cast<int>(mesh_.valence(c)), vd = static_cast<int>(mesh_.valence(d));
      const int before = dev(va) + dev(vb) + dev(vc) + dev(vd);
      const int after = dev(va - 1) + dev(vb - 1) + dev(vc + 1) + dev(vd + 1);
      if (after < before && va > 3 && vb > 3 && flip_is_sound(h0)) mesh_.flip(e);
    }
  }

  // Flips every edge whose opposite angles sum to more than pi (Delaunay): it raises the
  // smallest angle of the pair.
  int delaunay_flips() {
    int flips = 0;
    for (size_t i = 0; i < mesh_.n_edges(); ++i) {
      const OMesh::EdgeHandle e(static_cast<int>(i));
      if (mesh_.status(e).deleted() || mesh_.is_boundary(e)) continue;
      const auto h0 = mesh_.halfedge_handle(e, 0), h1 = mesh_.halfedge_handle(e, 1);
      const Vec3 a = pos(mesh_.to_vertex_handle(h0)), b = pos(mesh_.to_vertex_handle(h1));
      const Vec3 c = pos(mesh_.to_vertex_handle(mesh_.next_halfedge_handle(h0)));
      const Vec3 d = pos(mesh_.to_vertex_handle(mesh_.next_halfedge_handle(h1)));
      const auto angle = [](Vec3 apex, Vec3 p, Vec3 q) {
        return std::acos(std::clamp(dot(normalized(p - apex), normalized(q - apex)), -1.0, 1.0));
      };
      if (angle(c, a, b) + angle(d, a, b) <= kPi + 1e-6) continue;
      const int va = static_cast<int>(mesh_.valence(mesh_.to_vertex_handle(h0)));
      const int vb = static_cast<int>(mesh_.valence(mesh_.to_vertex_handle(h1)));
      if (va <= 3 || vb <= 3 || !flip_is_sound(h0)) continue;
      mesh_.flip(e);
      ++flips;
    }
    return flips;
  }

  // Moves each vertex towards the centroid of its neighbours within the tangent plane, then
  // back onto the surface.
  void tangential_relaxation() {
    mesh_.update_face_normals();
    mesh_.update_vertex_normals();
    std::vector<Vec3> next(mesh_.n_vertices());
    for (const auto v : mesh_.vertices()) {
      Vec3 c{};
      int n = 0;
      for (const auto w : mesh_.vv_range(v)) {
        c += pos(w);
        ++n;
      }
      const Vec3 p = pos(v);
      if (n == 0) {
        next[v.idx()] = p;
        continue;
      }
      c = c / n;
      const Vec3 nv = to_vec(mesh_.normal(v));
      const Vec3 delta = c - p;
      next[v.idx()] = project_to_surface(p + delta - dot(delta, nv) * nv);
    }
    for (const auto v : mesh_.vertices()) mesh_.set_point(v, to_om(next[v.idx()]));
    update_sizes();
  }

 private:
  // Collapsing v0 into v1 must not create an edge longer than the split threshold nor turn a
  // face over.
  bool collapse_keeps_shape(OMesh::HalfedgeHandle h, double t) const {
    const auto v0 = mesh_.from_vertex_handle(h), v1 = mesh_.to_vertex_handle(h);
    const Vec3 p1 = pos(v1);
    for (const auto w : mesh_.vv_range(v0)) {
      if (distance(pos(w), p1) > 4.0 / 3.0 * t) return false;
    }
    for (const auto f : mesh_.vf_range(v0)) {
      std::array<Vec3, 3> tri;
      bool has_v1 = false;
      int k = 0;
      for (const auto w : mesh_.fv_range(f)) {
        if (w == v1) has_v1 = true;
        tri[k++] = pos(w);
      }
      if (has_v1) continue;  // this face disappears
      const Vec3 n_old = cross(tri[1] - tri[0], tri[2] - tri[0]);
      k = 0;
      for (const auto w : mesh_.fv_range(f)) {
        if (w == v0) tri[k] = p1;
        ++k;
      }
      const Vec3 n_new = cross(tri[1] - tri[0], tri[2] - tri[0]);
      if (dot(normalized(n_old), normalized(n_new)) < 0.5) return false;
    }
    return true;
  }

  // The flip of h's edge is topologically allowed and both new triangles face the way the old
  // pair did.
  bool flip_is_sound(OMesh::HalfedgeHandle h0) const {
    const auto e = mesh_.edge_handle(h0);
    if (!mesh_.is_flip_ok(e)) return false;
    const auto h1 = mesh_.opposite_halfedge_handle(h0);
    const Vec3 a = pos(mesh_.to_vertex_handle(h0)), b = pos(mesh_.to_vertex_handle(h1));
    const Vec3 c = pos(mesh_.to_vertex_handle(mesh_.next_halfedge_handle(h0)));
    const Vec3 d = pos(mesh_.to_vertex_handle(mesh_.next_halfedge_handle(h1)));
    // Faces (b, a, c) and (a, b, d) become (c, d, a)... written out with their orientation:
    // old f0 = (b, a, c), f1 = (a, b, d); new g0 = (c, d, b)?  Use normals instead of order.
    const Vec3 n_old = normalized(cross(a - b, c - b)) + normalized(cross(b - a, d - a));
    const Vec3 g0 = cross(d - c, a - c);  // triangle (c, d, a)
    const Vec3 g1 = cross(c - d, b - d);  // triangle (d, c, b)
    const double area_min = 1e-12;
    if (norm(g0) < area_min || norm(g1) < area_min) return false;
    return dot(normalized(g0), n_old) > 0.2 && dot(normalized(g1), n_old) > 0.2;
  }

  OMesh& mesh_;
  double scale_;
  OpenMesh::VPropHandleT<double> size_;
};

struct MeshData {
  std::vector<Vec3> positions;
  std::vector<Face> faces;
};

MeshData remesh(const SoupMesh& soup, int target_vertices) {
  OMesh mesh;
  std::vector<OMesh::VertexHandle> vh(soup.positions.size());
  for (size_t i = 0; i < soup.positions.size(); ++i)
    vh[i] = mesh.add_vertex(to_om(soup.positions[i]));
  int rejected = 0;
  for (const Face& f : soup.faces) {
    if (!mesh.add_face(vh[f[0]], vh[f[1]], vh[f[2]]).is_valid()) ++rejected;
  }
  if (rejected > 0) spdlog::warn("mannequin: {} polygoniser faces were not manifold", rejected);

  // Global scale of the sizing field for the vertex budget: an isotropic mesh with edge length
  // s has about 4 A / (sqrt(3) s^2) faces on area A, and V ~ F / 2 on a closed surface.
  // Every 8th face, weighted 8x: an estimate is all the budget needs.
  double density = 0;  // integral of 1 / s^2 over the surface
  for (const auto f : mesh.faces()) {
    if (f.idx() % 8 != 0) continue;
    std::array<Vec3, 3> t;
    int k = 0;
    for (const auto v : mesh.fv_range(f)) t[k++] = to_vec(mesh.point(v));
    const double area = 0.5 * norm(cross(t[1] - t[0], t[2] - t[0]));
    const double s = edge_length_field((t[0] + t[1] + t[2]) / 3.0);
    density += 8.0 * area / (s * s);
  }
  const double predicted = 0.5 * 4.0 / std::sqrt(3.0) * density;
  const double scale = std::sqrt(predicted / target_vertices);
  spdlog::debug("mannequin: sizing scale {:.3f}", scale);

  Remesher r(&mesh, scale);
  for (int it = 0; it < 12; ++it) {
    r.split_long_edges();
    r.collapse_short_edges();
    r.equalize_valences();
    r.tangential_relaxation();
  }
  for (int it = 0; it < 6; ++it) {
    r.delaunay_flips();
    r.tangential_relaxation();
  }
  r.delaunay_flips();
  mesh.garbage_collection();

  MeshData out;
  out.positions.reserve(mesh.n_vertices());
  for (const auto v : mesh.vertices()) out.positions.push_back(to_vec(mesh.point(v)));
  for (const auto f : mesh.faces()) {
    Face g;
    int k = 0;
    for (const auto v : mesh.fv_range(f)) g[k++] = v.idx();
    out.faces.push_back(g);
  }
  return out;
}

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
DofSpec dof(std::string name, Vec3 axis, double lo_deg, double hi_deg) {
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
  J[kRoot].dofs = {dof("humanoid_root.rx", {1, 0, 0}, -180, 180),
                   dof("humanoid_root.ry", {0, 1, 0}, -180, 180),
                   dof("humanoid_root.rz", {0, 0, 1}, -180, 180)};
  J[kVl1].dofs = {dof("vl1.flexion", {1, 0, 0}, -30, 70), dof("vl1.lateral", {0, 0, -1}, -35, 35),
                  dof("vl1.twist", {0, 1, 0}, -45, 45)};
  J[kSkullbase].dofs = {dof("skullbase.flexion", {1, 0, 0}, -50, 60),
                        dof("skullbase.lateral", {0, 0, -1}, -40, 40),
                        dof("skullbase.twist", {0, 1, 0}, -70, 70)};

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
    J[sc].dofs = {dof(pre + "sternoclavicular.elevation", A({0, 0, 1}), -10, 30),
                  dof(pre + "sternoclavicular.protraction", A({0, -1, 0}), -20, 25)};
    // Rest: arm 50 degrees abducted from hanging, so adduction to hanging is -50.
    J[sh].dofs = {dof(pre + "shoulder.flexion", A({-1, 0, 0}), -50, 150),
                  dof(pre + "shoulder.abduction", A({0, 0, 1}), -55, 120),
                  dof(pre + "shoulder.twist", A(kArmDir), -70, 70)};
    J[el].dofs = {dof(pre + "elbow.flexion", A(elbow_axis), 0, 150)};
    J[wr].dofs = {dof(pre + "wrist.flexion", A(wrist_flex_axis), -70, 80),
                  dof(pre + "wrist.deviation", A(kPalmNormal), -25, 35)};
    // Hip flexion swings the thigh forward; knee flexion the shank backward.
    J[hip].dofs = {dof(pre + "hip.flexion", A({-1, 0, 0}), -25, 120),
                   dof(pre + "hip.abduction", A({0, 0, 1}), -25, 45),
                   dof(pre + "hip.twist", A({0, -1, 0}), -40, 40)};
    J[kn].dofs = {dof(pre + "knee.flexion", A({1, 0, 0}), 0, 150)};
    J[an].dofs = {dof(pre + "ankle.flexion", A({-1, 0, 0}), -50, 20)};  // + = dorsiflexion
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

// ---- Skin weights ----------------------------------------------------------------------------
double point_segment_distance(Vec3 p, Vec3 a, Vec3 b) {
  const Vec3 ab = b - a;
  const double t = std::clamp(dot(p - a, ab) / dot(ab, ab), 0.0, 1.0);
  return distance(p, a + t * ab);
}

// The bone whose segment a surface point belongs to: the part with the smallest distance,
// refined by the nearest bone segment on the trunk and neck.
int bone_of(Vec3 p, const Skeleton& s) {
  PartDistances parts;
  body_sdf(p, &parts);
  const int part = static_cast<int>(std::min_element(parts.begin(), parts.end()) - parts.begin());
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
  const bool left = part < kPartUpperArmR;
  static constexpr int kLeft[kSidePartCount] = {kLShoulder, kLElbow, kLWrist,
                                                kLHip,      kLKnee,  kLAnkle};
  static constexpr int kRight[kSidePartCount] = {kRShoulder, kRElbow, kRWrist,
                                                 kRHip,      kRKnee,  kRAnkle};
  const int i = (part - kPartUpperArmL) % kSidePartCount;
  return left ? kLeft[i] : kRight[i];
}

// One-hot part labels diffused over the mesh graph: smooth, and unlike Euclidean falloffs they
// never leak between limbs that are close in space (the thighs, an arm and the chest).
std::vector<SkinInfluences> skin_weights(const MeshData& m, const Skeleton& s) {
  const size_t n = m.positions.size();
  std::vector<std::array<double, kJointCount>> w(n);
  for (size_t i = 0; i < n; ++i) {
    w[i].fill(0.0);
    w[i][bone_of(m.positions[i], s)] = 1.0;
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
      for (int b = 0; b < kJointCount; ++b) next[i][b] = 0.5 * w[i][b] + 0.5 * avg[b] * inv;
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

Template build_mannequin() {
  const auto t0 = std::chrono::steady_clock::now();
  const SoupMesh soup = largest_component(marching_tetrahedra(0.015));
  const auto t1 = std::chrono::steady_clock::now();
  const MeshData m = remesh(soup, 1250);
  const auto t2 = std::chrono::steady_clock::now();

  Template t;
  t.name = "mannequin";
  t.skeleton = build_skeleton(m);
  t.mesh.positions = m.positions;
  t.mesh.faces = m.faces;
  t.mesh.normals = vertex_normals(m);
  t.mesh.skin = skin_weights(m, t.skeleton);
  t.landmarks = landmark_definitions(m, t.skeleton);
  t.provenance = "scanrig make_mannequin (implicit body, marching tetrahedra, isotropic remesh)";
  // The single pelt chart (seams from the skeleton's sites, model/template.h).
  if (const StatusOr<PeltReport> uv = apply_humanoid_pelt_uv(&t); uv.ok()) {
    spdlog::debug("mannequin: pelt UV {}, stretch mean {:.3f} max {:.3f}", uv->method,
                  uv->stats.mean_stretch, uv->stats.max_stretch);
  } else {
    spdlog::warn("mannequin: no pelt UV: {}", std::string(uv.status().message()));
  }
  const auto t3 = std::chrono::steady_clock::now();
  const auto ms = [](auto a, auto b) {
    return std::chrono::duration<double, std::milli>(b - a).count();
  };
  spdlog::debug(
      "mannequin: {} vertices, {} faces (polygonise {:.0f} ms with {} faces, remesh {:.0f} ms, "
      "rig {:.0f} ms)",
      t.mesh.vertex_count(), t.mesh.face_count(), ms(t0, t1), soup.faces.size(), ms(t1, t2),
      ms(t2, t3));
  return t;
}

}  // namespace

double mannequin_signed_distance(Vec3 p) { return body_sdf(p, nullptr); }

Template make_mannequin() {
  // Built once per process: every caller gets a copy of the same, deterministic template.
  static const Template cached = build_mannequin();
  return cached;
}

}  // namespace scanrig
