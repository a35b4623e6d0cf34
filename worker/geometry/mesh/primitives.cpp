#include "mesh/primitives.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "mesh/subdivide.h"

namespace scanrig {

TriangleMesh icosphere(int subdivisions, double radius) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  TriangleMesh m;
  m.positions = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                 {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  m.faces = {{0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
             {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
             {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (Vec3& p : m.positions) p = normalized(p);
  for (int s = 0; s < subdivisions; ++s) {
    m = subdivide_once(m);
    for (Vec3& p : m.positions) p = normalized(p);
  }
  for (Vec3& p : m.positions) p *= radius;
  return m;
}

TriangleMesh cube(double size) {
  const double h = 0.5 * size;
  TriangleMesh m;
  for (int i = 0; i < 8; ++i) {
    m.positions.push_back({(i & 1) ? h : -h, (i & 2) ? h : -h, (i & 4) ? h : -h});
  }
  // Two triangles per side, counter-clockwise seen from outside.
  m.faces = {{0, 2, 3}, {0, 3, 1},   // z = -h
             {4, 5, 7}, {4, 7, 6},   // z = +h
             {0, 1, 5}, {0, 5, 4},   // y = -h
             {2, 6, 7}, {2, 7, 3},   // y = +h
             {0, 4, 6}, {0, 6, 2},   // x = -h
             {1, 3, 7}, {1, 7, 5}};  // x = +h
  return m;
}

TriangleMesh torus(double major_radius, double minor_radius, int major_segments,
                   int minor_segments) {
  major_segments = std::max(3, major_segments);
  minor_segments = std::max(3, minor_segments);
  TriangleMesh m;
  const double two_pi = 2 * std::numbers::pi;
  for (int i = 0; i < major_segments; ++i) {
    const double u = two_pi * i / major_segments;
    for (int j = 0; j < minor_segments; ++j) {
      const double v = two_pi * j / minor_segments;
      const double r = major_radius + minor_radius * std::cos(v);
      m.positions.push_back({r * std::cos(u), minor_radius * std::sin(v), -r * std::sin(u)});
    }
  }
  auto id = [&](int i, int j) {
    return (i % major_segments) * minor_segments + (j % minor_segments);
  };
  for (int i = 0; i < major_segments; ++i) {
    for (int j = 0; j < minor_segments; ++j) {
      const int a = id(i, j), b = id(i + 1, j), c = id(i + 1, j + 1), d = id(i, j + 1);
      m.faces.push_back({a, b, c});
      m.faces.push_back({a, c, d});
    }
  }
  return m;
}

TriangleMesh capsule(double radius, double cylinder_length, int segments, int cap_rings,
                     int cylinder_rings) {
  segments = std::max(3, segments);
  cap_rings = std::max(1, cap_rings);
  cylinder_rings = std::max(1, cylinder_rings);
  TriangleMesh m;
  const double half = 0.5 * cylinder_length;
  // Rings from top to bottom: cap_rings on the upper hemisphere (the last one at the equator,
  // y = +half), cylinder_rings - 1 inside the cylinder, then the lower hemisphere mirrored.
  std::vector<std::pair<double, double>> rings;  // (y, ring radius)
  for (int k = 1; k <= cap_rings; ++k) {
    const double phi = 0.5 * std::numbers::pi * k / cap_rings;  // from the pole
    rings.push_back({half + radius * std::cos(phi), radius * std::sin(phi)});
  }
  for (int k = 1; k < cylinder_rings; ++k) {
    rings.push_back({half - cylinder_length * k / cylinder_rings, radius});
  }
  for (int k = cap_rings; k >= 1; --k) {
    const double phi = 0.5 * std::numbers::pi * k / cap_rings;
    rings.push_back({-half - radius * std::cos(phi), radius * std::sin(phi)});
  }
  m.positions.push_back({0, half + radius, 0});  // top pole
  for (const auto& [y, r] : rings) {
    for (int s = 0; s < segments; ++s) {
      const double a = 2 * std::numbers::pi * s / segments;
      m.positions.push_back({r * std::cos(a), y, -r * std::sin(a)});
    }
  }
  const int bottom = static_cast<int>(m.positions.size());
  m.positions.push_back({0, -half - radius, 0});
  auto id = [&](int ring, int s) { return 1 + ring * segments + (s % segments); };
  // Angle increases counter-clockwise seen from +y, so (pole, s, s+1) faces up/outward.
  for (int s = 0; s < segments; ++s) m.faces.push_back({0, id(0, s), id(0, s + 1)});
  const int nr = static_cast<int>(rings.size());
  for (int r = 0; r + 1 < nr; ++r) {
    for (int s = 0; s < segments; ++s) {
      const int a = id(r, s), b = id(r + 1, s), c = id(r + 1, s + 1), d = id(r, s + 1);
      m.faces.push_back({a, b, c});
      m.faces.push_back({a, c, d});
    }
  }
  for (int s = 0; s < segments; ++s) m.faces.push_back({bottom, id(nr - 1, s + 1), id(nr - 1, s)});
  return m;
}

}  // namespace scanrig
