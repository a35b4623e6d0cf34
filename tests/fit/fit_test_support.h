#pragma once
// Helpers for the fit tests and benchmarks: procedural meshes, minimal OBJ/PLY readers for the
// shared data, area-uniform surface samples and an exact point-to-surface distance (AABB tree
// over triangles with Ericson's closest point on a triangle), as the pairs README measures.
//
// Private to tests/fit and tests/bench/fit_*; the project's io/ and metrics/ modules replace
// these where they exist.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <numeric>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "mesh/triangle_mesh.h"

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

/// Wavefront OBJ: "v" and "f" (polygons fan-triangulated, v/vt/vn indices, negative indices).
inline bool read_obj(const std::string& path, TriangleMesh& mesh) {
  std::ifstream in(path);
  if (!in) return false;
  std::string line;
  while (std::getline(in, line)) {
    if (line.size() < 2) continue;
    if (line[0] == 'v' && line[1] == ' ') {
      Vec3 p;
      if (std::sscanf(line.c_str() + 2, "%lf %lf %lf", &p.x, &p.y, &p.z) == 3)
        mesh.positions.push_back(p);
    } else if (line[0] == 'f' && line[1] == ' ') {
      std::istringstream ss(line.substr(2));
      std::string tok;
      std::vector<int32_t> poly;
      while (ss >> tok) {
        const long idx = std::strtol(tok.c_str(), nullptr, 10);
        poly.push_back(static_cast<int32_t>(idx < 0 ? static_cast<long>(mesh.positions.size()) + idx
                                                    : idx - 1));
      }
      for (size_t k = 2; k < poly.size(); ++k)
        mesh.faces.push_back({poly[0], poly[k - 1], poly[k]});
    }
  }
  return !mesh.positions.empty();
}

/// Binary little-endian PLY with float x y z (other float vertex properties skipped) and
/// "list uchar int vertex_indices" faces.
inline bool read_ply(const std::string& path, TriangleMesh& mesh) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::string line;
  size_t nv = 0, nf = 0, vprops = 0;
  bool in_vertex = false;
  while (std::getline(in, line)) {
    if (line.rfind("element vertex", 0) == 0) {
      nv = std::stoul(line.substr(15));
      in_vertex = true;
    } else if (line.rfind("element face", 0) == 0) {
      nf = std::stoul(line.substr(13));
      in_vertex = false;
    } else if (line.rfind("property float", 0) == 0 && in_vertex) {
      ++vprops;
    } else if (line.rfind("end_header", 0) == 0) {
      break;
    }
  }
  if (vprops < 3) return false;
  std::vector<float> v(nv * vprops);
  in.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(v.size() * 4));
  mesh.positions.resize(nv);
  for (size_t i = 0; i < nv; ++i)
    mesh.positions[i] = {v[i * vprops], v[i * vprops + 1], v[i * vprops + 2]};
  for (size_t f = 0; f < nf; ++f) {
    unsigned char c = 0;
    in.read(reinterpret_cast<char*>(&c), 1);
    std::vector<int32_t> idx(c);
    in.read(reinterpret_cast<char*>(idx.data()), static_cast<std::streamsize>(4 * c));
    for (size_t k = 2; k < idx.size(); ++k) mesh.faces.push_back({idx[0], idx[k - 1], idx[k]});
  }
  return static_cast<bool>(in);
}

inline bool read_any(const std::string& path, TriangleMesh& mesh) {
  if (path.size() > 4 && path.substr(path.size() - 4) == ".obj") return read_obj(path, mesh);
  return read_ply(path, mesh);
}

/// Area-uniform samples on the mesh surface.
inline std::vector<Vec3> sample_surface(const TriangleMesh& m, size_t n, uint32_t seed) {
  std::vector<double> cdf(m.faces.size());
  double total = 0;
  for (size_t f = 0; f < m.faces.size(); ++f) {
    const Face& t = m.faces[f];
    total +=
        0.5 * norm(cross(
                  m.positions[static_cast<size_t>(t[1])] - m.positions[static_cast<size_t>(t[0])],
                  m.positions[static_cast<size_t>(t[2])] - m.positions[static_cast<size_t>(t[0])]));
    cdf[f] = total;
  }
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Vec3> out(n);
  for (size_t s = 0; s < n; ++s) {
    const size_t f =
        static_cast<size_t>(std::lower_bound(cdf.begin(), cdf.end(), u(rng) * total) - cdf.begin());
    const Face& t = m.faces[std::min(f, m.faces.size() - 1)];
    double a = u(rng), b = u(rng);
    if (a + b > 1) {
      a = 1 - a;
      b = 1 - b;
    }
    const Vec3 p0 = m.positions[static_cast<size_t>(t[0])];
    out[s] = p0 + a * (m.positions[static_cast<size_t>(t[1])] - p0) +
             b * (m.positions[static_cast<size_t>(t[2])] - p0);
  }
  return out;
}

/// Ericson, Real-Time Collision Detection 5.1.5.
inline Vec3 closest_on_triangle(Vec3 p, Vec3 a, Vec3 b, Vec3 c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vec3 bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
  const Vec3 cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double denom = va + vb + vc;
  if (!(std::abs(denom) > 1e-300)) return a;
  return a + (vb / denom) * ab + (vc / denom) * ac;
}

/// Exact distance from points to a triangle mesh's surface (AABB tree, best-first descent).
class SurfaceDistance {
 public:
  explicit SurfaceDistance(const TriangleMesh& m) : m_(m) {
    order_.resize(m.faces.size());
    std::iota(order_.begin(), order_.end(), 0u);
    centroid_.resize(m.faces.size());
    for (size_t f = 0; f < m.faces.size(); ++f) centroid_[f] = (p(f, 0) + p(f, 1) + p(f, 2)) / 3;
    if (!m.faces.empty()) build(0, static_cast<uint32_t>(m.faces.size()));
  }

  double distance_to(Vec3 q) const {
    double best = 1e300;
    if (!nodes_.empty()) descend(0, q, best);
    return std::sqrt(best);
  }

 private:
  struct Node {
    Vec3 lo, hi;
    uint32_t begin, end;
    int32_t left = -1, right = -1;
  };
  Vec3 p(size_t f, int k) const {
    return m_.positions[static_cast<size_t>(m_.faces[f][static_cast<size_t>(k)])];
  }
  static double box_d2(const Node& n, Vec3 q) {
    double d = 0;
    for (int c = 0; c < 3; ++c) {
      const double v = std::max({n.lo[c] - q[c], 0.0, q[c] - n.hi[c]});
      d += v * v;
    }
    return d;
  }
  int32_t build(uint32_t b, uint32_t e) {
    Node n;
    n.lo = {1e300, 1e300, 1e300};
    n.hi = {-1e300, -1e300, -1e300};
    for (uint32_t i = b; i < e; ++i)
      for (int k = 0; k < 3; ++k) {
        const Vec3 v = p(order_[i], k);
        for (int c = 0; c < 3; ++c) {
          n.lo[c] = std::min(n.lo[c], v[c]);
          n.hi[c] = std::max(n.hi[c], v[c]);
        }
      }
    n.begin = b;
    n.end = e;
    const auto id = static_cast<int32_t>(nodes_.size());
    nodes_.push_back(n);
    if (e - b > 4) {
      const Vec3 ext = n.hi - n.lo;
      const int axis = ext.x > ext.y ? (ext.x > ext.z ? 0 : 2) : (ext.y > ext.z ? 1 : 2);
      const uint32_t mid = (b + e) / 2;
      std::nth_element(
          order_.begin() + b, order_.begin() + mid, order_.begin() + e,
          [&](uint32_t x, uint32_t y) { return centroid_[x][axis] < centroid_[y][axis]; });
      const int32_t l = build(b, mid);
      const int32_t r = build(mid, e);
      nodes_[static_cast<size_t>(id)].left = l;
      nodes_[static_cast<size_t>(id)].right = r;
    }
    return id;
  }
  void descend(int32_t id, Vec3 q, double& best) const {
    const Node& n = nodes_[static_cast<size_t>(id)];
    if (n.left < 0) {
      for (uint32_t i = n.begin; i < n.end; ++i) {
        const size_t f = order_[i];
        best = std::min(best, squared_norm(q - closest_on_triangle(q, p(f, 0), p(f, 1), p(f, 2))));
      }
      return;
    }
    const double dl = box_d2(nodes_[static_cast<size_t>(n.left)], q);
    const double dr = box_d2(nodes_[static_cast<size_t>(n.right)], q);
    const int32_t first = dl < dr ? n.left : n.right, second = dl < dr ? n.right : n.left;
    if (std::min(dl, dr) < best) descend(first, q, best);
    if (std::max(dl, dr) < best) descend(second, q, best);
  }

  const TriangleMesh& m_;
  std::vector<uint32_t> order_;
  std::vector<Vec3> centroid_;
  std::vector<Node> nodes_;
};

struct DistanceSummary {
  double mean = 0, rms = 0, max = 0;
};

inline DistanceSummary summarize(const std::vector<double>& d) {
  DistanceSummary s;
  for (double v : d) {
    s.mean += v;
    s.rms += v * v;
    s.max = std::max(s.max, v);
  }
  if (!d.empty()) {
    s.mean /= static_cast<double>(d.size());
    s.rms = std::sqrt(s.rms / static_cast<double>(d.size()));
  }
  return s;
}

/// Distances from `points` to the surface of `mesh`.
inline DistanceSummary points_to_surface(const std::vector<Vec3>& points,
                                         const TriangleMesh& mesh) {
  SurfaceDistance sd(mesh);
  std::vector<double> d(points.size());
  for (size_t i = 0; i < points.size(); ++i) d[i] = sd.distance_to(points[i]);
  return summarize(d);
}

}  // namespace scanrig::fit_testing
