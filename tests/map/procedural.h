#pragma once
// Procedural control meshes and scans for the map / reconstruct / metrics tests and
// benchmarks: a latitude-longitude sphere with a single-chart UV (cut along the meridian
// phi = 0, every pole triangle with its own pole corner in the chart), smooth detail of a few
// millimetres, and scans that are either displaced subdivisions of the control mesh (so the
// exact answer is known) or an independent, finer tessellation of a displaced sphere.
#include <cmath>
#include <numbers>

#include "mesh/triangle_mesh.h"

namespace scanrig::testing {

/// UV sphere: n_lat bands, n_lon sectors; chart in [margin, 1 - margin]^2.
inline TriangleMesh make_uv_sphere(double radius, int n_lon, int n_lat, double margin = 0.02) {
  TriangleMesh m;
  const double pi = std::numbers::pi;
  auto dir = [&](int j, int i) {
    const double th = pi * j / n_lat, ph = 2 * pi * i / n_lon;
    return Vec3{std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)};
  };
  auto chart = [&](double u, double v) {
    return Vec2{margin + (1 - 2 * margin) * u, margin + (1 - 2 * margin) * v};
  };
  m.positions.push_back({0, 0, radius});
  for (int j = 1; j < n_lat; ++j)
    for (int i = 0; i < n_lon; ++i) m.positions.push_back(radius * dir(j, i));
  m.positions.push_back({0, 0, -radius});
  const int south = static_cast<int>(m.positions.size()) - 1;
  auto vid = [&](int j, int i) { return 1 + (j - 1) * n_lon + (i % n_lon); };
  // Ring UVs: n_lon + 1 columns (the last duplicates the first: the seam).
  for (int j = 1; j < n_lat; ++j)
    for (int i = 0; i <= n_lon; ++i)
      m.uvs.push_back(chart(static_cast<double>(i) / n_lon, 1.0 - static_cast<double>(j) / n_lat));
  auto uid = [&](int j, int i) { return (j - 1) * (n_lon + 1) + i; };
  const int north_uv = static_cast<int>(m.uvs.size());
  for (int i = 0; i < n_lon; ++i) m.uvs.push_back(chart((i + 0.5) / n_lon, 1.0));
  const int south_uv = static_cast<int>(m.uvs.size());
  for (int i = 0; i < n_lon; ++i) m.uvs.push_back(chart((i + 0.5) / n_lon, 0.0));
  auto add = [&](Face f, Face uf) {
    // Outward (counter-clockwise seen from outside): the sphere is centred at the origin.
    const Vec3 a = m.positions[f[0]], b = m.positions[f[1]], c = m.positions[f[2]];
    if (dot(cross(b - a, c - a), a + b + c) < 0) {
      std::swap(f[1], f[2]);
      std::swap(uf[1], uf[2]);
    }
    m.faces.push_back(f);
    m.uv_faces.push_back(uf);
  };
  for (int i = 0; i < n_lon; ++i) {
    add({0, vid(1, i), vid(1, i + 1)}, {north_uv + i, uid(1, i), uid(1, i + 1)});
    for (int j = 1; j + 1 < n_lat; ++j) {
      add({vid(j, i), vid(j + 1, i), vid(j + 1, i + 1)},
          {uid(j, i), uid(j + 1, i), uid(j + 1, i + 1)});
      add({vid(j, i), vid(j + 1, i + 1), vid(j, i + 1)},
          {uid(j, i), uid(j + 1, i + 1), uid(j, i + 1)});
    }
    add({south, vid(n_lat - 1, i + 1), vid(n_lat - 1, i)},
        {south_uv + i, uid(n_lat - 1, i + 1), uid(n_lat - 1, i)});
  }
  return m;
}

/// Smooth detail of amplitude `amplitude_m` over 3D space (continuous across chart seams), a
/// few bumps per 10 cm: what a scan adds to a fitted control mesh.
inline double detail_m(Vec3 p, double amplitude_m = 0.005) {
  return amplitude_m *
         (0.6 * std::sin(37 * p.x + 0.4) * std::sin(29 * p.y + 1.1) * std::cos(23 * p.z) +
          0.4 * std::sin(61 * p.z + 17 * p.x));
}

/// An independent tessellation of the displaced sphere: radius R + detail along the radius.
inline TriangleMesh make_detailed_sphere_scan(double radius, int n_lon, int n_lat,
                                              double amplitude_m = 0.005) {
  TriangleMesh s = make_uv_sphere(radius, n_lon, n_lat);
  for (Vec3& p : s.positions) {
    const Vec3 dir = normalized(p);
    p = (radius + detail_m(radius * dir, amplitude_m)) * dir;
  }
  s.uvs.clear();
  s.uv_faces.clear();
  return s;
}

}  // namespace scanrig::testing
