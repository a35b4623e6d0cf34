#pragma once
// Helpers for the fit tests and benchmarks: procedural meshes, mesh files through io/, scans as
// area-uniform samples and Metro-style surface distances through metrics/ (the measure of the
// pairs README: area-uniform samples, exact point-to-triangle distance).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "io/mesh_file.h"
#include "mesh/triangle_mesh.h"
#include "metrics/surface_distance.h"

namespace scanrig::fit_testing {

/// Icosahedron subdivided `levels` times, projected on a sphere.
inline TriangleMesh icosphere(int levels, double radius = 1.0, Vec3 center = {}) {
  const double t = (1 + std::sqrt(5.0)) / 2;
  TriangleMesh m;
  m.positions = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                 {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  m.faces = {{0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
             {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
             {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (Vec3& p : m.positions) p = normalized(p);
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int32_t, int32_t>, int32_t> mid;
    auto midpoint = [&](int32_t a, int32_t b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      m.positions.push_back(
          normalized(m.positions[static_cast<size_t>(a)] + m.positions[static_cast<size_t>(b)]));
      const auto id = static_cast<int32_t>(m.positions.size() - 1);
      mid[key] = id;
      return id;
    };
    std::vector<Face> faces;
    for (const Face& f : m.faces) {
      const int32_t a = midpoint(f[0], f[1]), b = midpoint(f[1], f[2]), c = midpoint(f[2], f[0]);
      faces.push_back({f[0], a, c});
      faces.push_back({f[1], b, a});
      faces.push_back({f[2], c, b});
      faces.push_back({a, b, c});
    }
    m.faces = std::move(faces);
  }
  for (Vec3& p : m.positions) p = center + radius * p;
  return m;
}

inline double mean_edge(const TriangleMesh& m) {
  double sum = 0;
  size_t n = 0;
  for (const Face& f : m.faces)
    for (int k = 0; k < 3; ++k) {
      sum += distance(m.positions[static_cast<size_t>(f[k])],
                      m.positions[static_cast<size_t>(f[(k + 1) % 3])]);
      ++n;
    }
  return n ? sum / static_cast<double>(n) : 0;
}

inline Bounds bounds_of(const std::vector<Vec3>& pts) {
  Bounds b;
  for (const Vec3& p : pts) {
    b.min = {std::min(b.min.x, p.x), std::min(b.min.y, p.y), std::min(b.min.z, p.z)};
    b.max = {std::max(b.max.x, p.x), std::max(b.max.y, p.y), std::max(b.max.z, p.z)};
  }
  return b;
}

/// Reads a mesh through io/ (PLY, OBJ, Draco); false with a message on stderr on failure.
inline bool read_any(const std::string& path, TriangleMesh& mesh) {
  StatusOr<TriangleMesh> m = read_mesh(path);
  if (!m.ok()) {
    std::fprintf(stderr, "%s: %s\n", path.c_str(), std::string(m.status().message()).c_str());
    return false;
  }
  mesh = *std::move(m);
  return true;
}

/// A scan as `count` area-uniform samples of a scan mesh with their triangles' normals: what a
/// scanner's point cloud looks like, whatever the mesh's own vertex density (nefertiti's
/// vertices crowd in the face and thin out on the crown).
inline PointCloud uniform_scan(const TriangleMesh& mesh, int64_t count, uint64_t seed = 1) {
  std::vector<int32_t> faces;
  PointCloud cloud;
  cloud.positions = sample_surface_uniform(mesh, count, seed, &faces);
  cloud.normals.resize(cloud.positions.size());
  for (size_t s = 0; s < faces.size(); ++s) {
    const Face& t = mesh.faces[static_cast<size_t>(faces[s])];
    const Vec3 a = mesh.positions[static_cast<size_t>(t[0])];
    cloud.normals[s] = normalized(cross(mesh.positions[static_cast<size_t>(t[1])] - a,
                                        mesh.positions[static_cast<size_t>(t[2])] - a));
  }
  return cloud;
}

/// One-sided Metro distance from the surface of `from` to the surface of `to` (metrics/).
inline DirectionalDistance surface_to_surface(const TriangleMesh& from, const TriangleMesh& to,
                                              int64_t samples = 200000) {
  MetricSettings ms;
  ms.samples = samples;
  ms.both_directions = false;
  ms.per_vertex_error = false;
  ms.threads = 2;
  StatusOr<MetricReport> r = evaluate(from, to, ms);
  if (!r.ok()) {
    std::fprintf(stderr, "evaluate: %s\n", std::string(r.status().message()).c_str());
    DirectionalDistance bad;
    bad.mean_m = bad.rms_m = bad.max_m = std::numeric_limits<double>::infinity();
    return bad;
  }
  return r->forward;
}

}  // namespace scanrig::fit_testing
