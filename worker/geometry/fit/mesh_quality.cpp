#include "fit/mesh_quality.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <unordered_map>
#include <vector>

namespace scanrig {
namespace {

Vec3 corner(const TriangleMesh& m, const Face& f, int k) {
  return m.positions[static_cast<size_t>(f[static_cast<size_t>(k)])];
}

Vec3 scaled_normal(const TriangleMesh& m, const Face& f) {
  return cross(corner(m, f, 1) - corner(m, f, 0), corner(m, f, 2) - corner(m, f, 0));
}

double angle_between(Vec3 a, Vec3 b) { return std::atan2(norm(cross(a, b)), dot(a, b)); }

// Area-weighted mean of max(s1, 1/s2) of the UV -> 3D Jacobian, chart scaled to the surface's
// area (Sander et al. 2001 stretch, as UvChartStats). 0 if there are no UVs.
double uv_stretch(const TriangleMesh& m) {
  if (!m.has_uvs() || m.uv_faces.size() != m.faces.size()) return 0;
  double area3 = 0, area_uv = 0;
  for (size_t f = 0; f < m.faces.size(); ++f) {
    area3 += 0.5 * norm(scaled_normal(m, m.faces[f]));
    const Face& t = m.uv_faces[f];
    const Vec2 a = m.uvs[static_cast<size_t>(t[0])], b = m.uvs[static_cast<size_t>(t[1])],
               c = m.uvs[static_cast<size_t>(t[2])];
    area_uv += 0.5 * std::abs(cross(b - a, c - a));
  }
  if (area3 <= 0 || area_uv <= 0) return 0;
  const double k = std::sqrt(area3 / area_uv);  // UV scale that matches the areas
  double sum = 0, weight = 0;
  for (size_t f = 0; f < m.faces.size(); ++f) {
    const Face& t = m.uv_faces[f];
    const Vec2 q1 = k * m.uvs[static_cast<size_t>(t[0])], q2 = k * m.uvs[static_cast<size_t>(t[1])],
               q3 = k * m.uvs[static_cast<size_t>(t[2])];
    const double a2 = cross(q2 - q1, q3 - q1);  // twice the signed UV area
    const Vec3 p1 = corner(m, m.faces[f], 0), p2 = corner(m, m.faces[f], 1),
               p3 = corner(m, m.faces[f], 2);
    const double area = 0.5 * norm(cross(p2 - p1, p3 - p1));
    if (std::abs(a2) < 1e-300 || area <= 0) continue;
    const Vec3 ss = (p1 * (q2.y - q3.y) + p2 * (q3.y - q1.y) + p3 * (q1.y - q2.y)) / a2;
    const Vec3 st = (p1 * (q3.x - q2.x) + p2 * (q1.x - q3.x) + p3 * (q2.x - q1.x)) / a2;
    const double a = dot(ss, ss), b = dot(ss, st), c = dot(st, st);
    const double root = std::sqrt((a - c) * (a - c) + 4 * b * b);
    const double s1 = std::sqrt(0.5 * (a + c + root));
    const double s2 = std::sqrt(std::max(0.0, 0.5 * (a + c - root)));
    const double stretch = s2 > 1e-12 ? std::max(s1, 1 / s2) : 1e12;
    sum += area * stretch;
    weight += area;
  }
  return weight > 0 ? sum / weight : 0;
}

}  // namespace

MeshQuality measure_mesh_quality(const TriangleMesh& mesh, const TriangleMesh& reference) {
  MeshQuality q;
  const size_t nf = mesh.faces.size();
  if (nf == 0) return q;
  const bool same =
      reference.faces.size() == nf && reference.positions.size() == mesh.positions.size();
  std::vector<Vec3> normals(nf);
  double min_angle = std::numbers::pi, sum_min = 0;
  double total = 0, total0 = 0;
  std::vector<double> area(nf), area0(nf, 0);
  for (size_t f = 0; f < nf; ++f) {
    const Face& face = mesh.faces[f];
    normals[f] = scaled_normal(mesh, face);
    area[f] = 0.5 * norm(normals[f]);
    total += area[f];
    double tri_min = std::numbers::pi;
    for (int k = 0; k < 3; ++k) {
      const Vec3 p = corner(mesh, face, k);
      const Vec3 e1 = corner(mesh, face, (k + 1) % 3) - p, e2 = corner(mesh, face, (k + 2) % 3) - p;
      const double ang =
          (squared_norm(e1) > 0 && squared_norm(e2) > 0) ? angle_between(e1, e2) : 0.0;
      tri_min = std::min(tri_min, ang);
    }
    min_angle = std::min(min_angle, tri_min);
    sum_min += tri_min;
    if (area[f] < 1e-12 || tri_min < 0.1 * std::numbers::pi / 180) ++q.degenerate_triangles;
    if (same) {
      const Vec3 n0 = scaled_normal(reference, reference.faces[f]);
      area0[f] = 0.5 * norm(n0);
      total0 += area0[f];
      if (dot(n0, normals[f]) < 0) ++q.reversed_vs_reference;
    }
  }
  q.min_angle_deg = min_angle * 180 / std::numbers::pi;
  q.mean_min_angle_deg = sum_min / static_cast<double>(nf) * 180 / std::numbers::pi;

  // Folds: a face against the summed (area-weighted) normals of its edge neighbours.
  std::unordered_map<uint64_t, std::array<int32_t, 2>> edges;
  edges.reserve(nf * 2);
  for (size_t f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      const auto u = static_cast<uint32_t>(mesh.faces[f][static_cast<size_t>(k)]);
      const auto v = static_cast<uint32_t>(mesh.faces[f][static_cast<size_t>((k + 1) % 3)]);
      const uint64_t key = (static_cast<uint64_t>(std::min(u, v)) << 32) | std::max(u, v);
      auto [it, fresh] = edges.try_emplace(key, std::array<int32_t, 2>{-1, -1});
      (it->second[0] < 0 ? it->second[0] : it->second[1]) = static_cast<int32_t>(f);
      (void)fresh;
    }
  }
  auto folded = [&](const TriangleMesh& m, std::vector<Vec3> n) {
    std::vector<Vec3> neighbour_sum(nf);
    for (const auto& [key, fs] : edges) {
      if (fs[0] < 0 || fs[1] < 0) continue;
      neighbour_sum[static_cast<size_t>(fs[0])] += n[static_cast<size_t>(fs[1])];
      neighbour_sum[static_cast<size_t>(fs[1])] += n[static_cast<size_t>(fs[0])];
    }
    std::vector<bool> out(nf);
    for (size_t f = 0; f < nf; ++f) out[f] = dot(n[f], neighbour_sum[f]) < 0 || norm(n[f]) == 0;
    (void)m;
    return out;
  };
  const std::vector<bool> fold = folded(mesh, normals);
  std::vector<bool> fold0(nf, false);
  if (same) {
    std::vector<Vec3> n0(nf);
    for (size_t f = 0; f < nf; ++f) n0[f] = scaled_normal(reference, reference.faces[f]);
    fold0 = folded(reference, n0);
  }
  for (size_t f = 0; f < nf; ++f) {
    if (fold[f]) ++q.folded_triangles;
    if (fold[f] && !fold0[f]) ++q.flipped_triangles;
  }

  if (same && total > 0 && total0 > 0) {
    double sum = 0, mx = 1;
    for (size_t f = 0; f < nf; ++f) {
      const double a = area[f] / total, a0 = area0[f] / total0;
      const double r = (a > 0 && a0 > 0) ? std::max(a / a0, a0 / a) : 1e12;
      sum += a0 * r;
      mx = std::max(mx, r);
    }
    q.mean_area_distortion = sum;
    q.max_area_distortion = mx;
  }
  q.has_uvs = mesh.has_uvs();
  q.uv_stretch = uv_stretch(mesh);
  q.reference_uv_stretch = same ? uv_stretch(reference) : 0;
  return q;
}

}  // namespace scanrig
