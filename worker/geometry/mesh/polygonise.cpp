// Marching tetrahedra and the largest component (mesh/polygonise.h).
#include "mesh/polygonise.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <unordered_map>
#include <utility>
#include <vector>

namespace scanrig {

// The zero set of the piecewise-linear interpolant of the field on the Kuhn (6-tetrahedra per
// cube) triangulation of a regular grid: closed and 2-manifold since no sample is exactly 0.
PolygonSoup marching_tetrahedra(const ScalarGrid& grid) {
  const int nx = grid.nx, ny = grid.ny, nz = grid.nz;
  const double h = grid.spacing_m;
  const Vec3 lo = grid.origin;
  const auto index = [&](int i, int j, int k) { return grid.index(i, j, k); };
  const auto point = [&](int64_t id) {
    const int i = static_cast<int>(id % nx);
    const int j = static_cast<int>((id / nx) % ny);
    const int k = static_cast<int>(id / (static_cast<int64_t>(nx) * ny));
    return Vec3{lo.x + i * h, lo.y + j * h, lo.z + k * h};
  };
  // No sample exactly on the surface: the isosurface then stays a manifold.
  std::vector<float> value(grid.values);
  for (float& v : value) {
    if (std::abs(v) < 1e-9f) v = 1e-9f;
  }
  PolygonSoup out;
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
PolygonSoup largest_component(const PolygonSoup& in) {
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
  PolygonSoup out;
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

}  // namespace scanrig
