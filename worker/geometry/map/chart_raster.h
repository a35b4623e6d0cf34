#pragma once
// Module-internal: the one rasteriser of triangles in a displacement image's texel grid, shared
// by the map stage (scan triangles, the chart's coverage) and the vector map's bake (the
// control's own UV triangles). Texel convention of map/displacement_image.h.
#include <algorithm>
#include <cmath>

#include "core/vec.h"

namespace scanrig::map_internal {

/// Calls visit(x, y, l0, l1, l2) for every texel centre (x, y) inside triangle P (continuous
/// texel coordinates, uv_to_texel) with its barycentrics; centres on an edge (within 1e-9) count
/// as inside. Returns whether the triangle is non-degenerate in the grid.
template <class Visit>
bool raster_triangle(const Vec2 P[3], int width, int height, Visit&& visit) {
  const double area2 = cross(P[1] - P[0], P[2] - P[0]);
  if (!(std::abs(area2) > 1e-14)) return false;
  const double minx = std::min({P[0].x, P[1].x, P[2].x}), maxx = std::max({P[0].x, P[1].x, P[2].x});
  const double miny = std::min({P[0].y, P[1].y, P[2].y}), maxy = std::max({P[0].y, P[1].y, P[2].y});
  const int x0 = std::max(0, static_cast<int>(std::ceil(minx - 1e-9)));
  const int x1 = std::min(width - 1, static_cast<int>(std::floor(maxx + 1e-9)));
  const int y0 = std::max(0, static_cast<int>(std::ceil(miny - 1e-9)));
  const int y1 = std::min(height - 1, static_cast<int>(std::floor(maxy + 1e-9)));
  const double inv = 1.0 / area2;
  constexpr double kEps = 1e-9;
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      const Vec2 X{static_cast<double>(x), static_cast<double>(y)};
      const double l0 = cross(P[1] - X, P[2] - X) * inv;
      const double l1 = cross(P[2] - X, P[0] - X) * inv;
      const double l2 = 1 - l0 - l1;
      if (l0 >= -kEps && l1 >= -kEps && l2 >= -kEps) visit(x, y, l0, l1, l2);
    }
  }
  return true;
}

}  // namespace scanrig::map_internal
