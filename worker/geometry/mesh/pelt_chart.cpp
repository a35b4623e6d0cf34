// The pelt layout's shared geometry: local triangles, Jacobians, injectivity, chart quality,
// the cotangent Laplacian (mesh/pelt_uv_detail.h).
#include "mesh/pelt_uv_detail.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <numeric>
#include <queue>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <utility>

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseLU>

#include "absl/strings/str_cat.h"

namespace scanrig::pelt_detail {
namespace {

// A triangle in its own plane: p0 = (0,0), p1 on +x, p2 above. Keeps lengths and angles.
std::array<Vec2, 3> local_triangle(Vec3 a, Vec3 b, Vec3 c) {
  const Vec3 e1 = b - a, e2 = c - a;
  const double l1 = norm(e1);
  if (l1 <= 0) return {Vec2{}, Vec2{}, Vec2{}};
  const Vec3 x = e1 / l1;
  const double px = dot(e2, x);
  const double py = norm(cross(x, e2));
  return {Vec2{0, 0}, Vec2{l1, 0}, Vec2{px, py}};
}

bool segments_cross(Vec2 a, Vec2 b, Vec2 c, Vec2 d) {
  const double o1 = cross(b - a, c - a), o2 = cross(b - a, d - a);
  const double o3 = cross(d - c, a - c), o4 = cross(d - c, b - c);
  return ((o1 > 0 && o2 < 0) || (o1 < 0 && o2 > 0)) && ((o3 > 0 && o4 < 0) || (o3 < 0 && o4 > 0));
}

}  // namespace

uint64_t edge_key(int32_t a, int32_t b) {
  if (a > b) std::swap(a, b);
  return (static_cast<uint64_t>(static_cast<uint32_t>(a)) << 32) | static_cast<uint32_t>(b);
}

Vec2 perp(Vec2 a) { return {-a.y, a.x}; }

double signed_area(Vec2 a, Vec2 b, Vec2 c) { return 0.5 * cross(b - a, c - a); }

std::vector<Triangle2> local_triangles(const TriangleMesh& mesh) {
  std::vector<Triangle2> tris(mesh.faces.size());
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    const Face& face = mesh.faces[f];
    Triangle2& t = tris[f];
    t.p = local_triangle(mesh.positions[face[0]], mesh.positions[face[1]], mesh.positions[face[2]]);
    t.area = signed_area(t.p[0], t.p[1], t.p[2]);
    if (t.area <= 0) continue;  // degenerate: contributes nothing
    for (int k = 0; k < 3; ++k) {
      t.g[k] = (1.0 / (2.0 * t.area)) * perp(t.p[(k + 2) % 3] - t.p[(k + 1) % 3]);
    }
  }
  return tris;
}

// 2x2 singular values of J = [[a, b], [c, d]] (closed form).
std::pair<double, double> singular_values(double a, double b, double c, double d) {
  const double e = 0.5 * (a + d), f = 0.5 * (a - d), g = 0.5 * (c + b), h = 0.5 * (c - b);
  const double q = std::sqrt(e * e + h * h), r = std::sqrt(f * f + g * g);
  return {q + r, std::abs(q - r)};
}

// Jacobian of the map from the local triangle to UV.
std::array<double, 4> jacobian(const Triangle2& t, const std::array<Vec2, 3>& q) {
  std::array<double, 4> j{0, 0, 0, 0};
  for (int k = 0; k < 3; ++k) {
    j[0] += q[k].x * t.g[k].x;
    j[1] += q[k].x * t.g[k].y;
    j[2] += q[k].y * t.g[k].x;
    j[3] += q[k].y * t.g[k].y;
  }
  return j;
}

// Boundary half-edges of a UV indexing (edges used by one face only).
std::vector<Edge> uv_boundary_edges(const std::vector<Face>& uv_faces) {
  std::unordered_map<uint64_t, int> count;
  for (const Face& f : uv_faces)
    for (int k = 0; k < 3; ++k) ++count[edge_key(f[k], f[(k + 1) % 3])];
  std::vector<Edge> out;
  for (const Face& f : uv_faces)
    for (int k = 0; k < 3; ++k)
      if (count[edge_key(f[k], f[(k + 1) % 3])] == 1) out.push_back({f[k], f[(k + 1) % 3]});
  return out;
}

int count_boundary_crossings(const std::vector<Vec2>& uv, const std::vector<Edge>& boundary) {
  const size_t n = boundary.size();
  std::vector<std::array<double, 4>> box(n);
  for (size_t i = 0; i < n; ++i) {
    const Vec2 a = uv[boundary[i][0]], b = uv[boundary[i][1]];
    box[i] = {std::min(a.x, b.x), std::max(a.x, b.x), std::min(a.y, b.y), std::max(a.y, b.y)};
  }
  int crossings = 0;
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = i + 1; j < n; ++j) {
      const Edge& e = boundary[i];
      const Edge& f = boundary[j];
      if (e[0] == f[0] || e[0] == f[1] || e[1] == f[0] || e[1] == f[1]) continue;
      if (box[i][1] < box[j][0] || box[j][1] < box[i][0] || box[i][3] < box[j][2] ||
          box[j][3] < box[i][2])
        continue;
      if (segments_cross(uv[e[0]], uv[e[1]], uv[f[0]], uv[f[1]])) ++crossings;
    }
  }
  return crossings;
}

int count_flips(const std::vector<Vec2>& uv, const std::vector<Face>& uv_faces) {
  int flips = 0;
  for (const Face& f : uv_faces)
    if (!(signed_area(uv[f[0]], uv[f[1]], uv[f[2]]) > 0)) ++flips;
  return flips;
}

UvChartStats chart_stats(const std::vector<Triangle2>& tris, const std::vector<Vec2>& uv,
                         const std::vector<Face>& uv_faces) {
  UvChartStats stats;
  // Charts: union-find over UV vertices through faces.
  std::vector<int32_t> parent(uv.size());
  std::iota(parent.begin(), parent.end(), 0);
  std::function<int32_t(int32_t)> find = [&](int32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::vector<char> used(uv.size(), 0);
  for (const Face& f : uv_faces) {
    for (int k = 0; k < 3; ++k) used[f[k]] = 1;
    parent[find(f[1])] = find(f[0]);
    parent[find(f[2])] = find(f[0]);
  }
  for (size_t i = 0; i < uv.size(); ++i)
    if (used[i] && find(static_cast<int32_t>(i)) == static_cast<int32_t>(i)) ++stats.chart_count;
  stats.flipped_triangles = count_flips(uv, uv_faces);
  stats.boundary_crossings = count_boundary_crossings(uv, uv_boundary_edges(uv_faces));

  double area_3d = 0, area_uv = 0;
  for (size_t f = 0; f < uv_faces.size(); ++f) {
    area_3d += tris[f].area;
    area_uv += std::abs(signed_area(uv[uv_faces[f][0]], uv[uv_faces[f][1]], uv[uv_faces[f][2]]));
  }
  stats.uv_area_fraction = area_uv;
  if (area_3d <= 0 || area_uv <= 0) return stats;
  const double scale = std::sqrt(area_3d / area_uv);
  double sum = 0;
  for (size_t f = 0; f < uv_faces.size(); ++f) {
    if (tris[f].area <= 0) continue;
    const std::array<Vec2, 3> q{scale * uv[uv_faces[f][0]], scale * uv[uv_faces[f][1]],
                                scale * uv[uv_faces[f][2]]};
    const auto j = jacobian(tris[f], q);
    const auto [s1, s2] = singular_values(j[0], j[1], j[2], j[3]);
    const double det = j[0] * j[3] - j[1] * j[2];
    const double stretch =
        det > 0 && s2 > 0 ? std::max(s1, 1.0 / s2) : std::numeric_limits<double>::infinity();
    sum += tris[f].area * stretch;
    stats.max_stretch = std::max(stats.max_stretch, stretch);
  }
  stats.mean_stretch = sum / area_3d;
  return stats;
}

// The gradient-form Laplacian K = sum_t A_t g_i . g_j (the cotangent Laplacian), UV-indexed.
void add_laplacian(const std::vector<Triangle2>& tris, const std::vector<Face>& uv_faces,
                   int offset, Triplets* out) {
  for (size_t f = 0; f < uv_faces.size(); ++f) {
    const Triangle2& t = tris[f];
    if (t.area <= 0) continue;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        out->emplace_back(offset + uv_faces[f][i], offset + uv_faces[f][j],
                          t.area * dot(t.g[i], t.g[j]));
  }
}

bool injective(const std::vector<Vec2>& uv, const CutMesh& cut, const std::vector<Edge>& boundary) {
  return count_flips(uv, cut.uv_faces) == 0 && count_boundary_crossings(uv, boundary) == 0;
}

}  // namespace scanrig::pelt_detail
