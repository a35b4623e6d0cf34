#include "mesh/measure.h"

#include <algorithm>

#include "mesh/topology.h"
#include "mesh/triangle_geometry.h"

namespace scanrig {

Bounds compute_bounds(std::span<const Vec3> points) {
  Bounds b;
  for (const Vec3& p : points) {
    b.min = {std::min(b.min.x, p.x), std::min(b.min.y, p.y), std::min(b.min.z, p.z)};
    b.max = {std::max(b.max.x, p.x), std::max(b.max.y, p.y), std::max(b.max.z, p.z)};
  }
  return b;
}

Bounds compute_bounds(const TriangleMesh& mesh) { return compute_bounds(mesh.positions); }
Bounds compute_bounds(const PointCloud& cloud) { return compute_bounds(cloud.positions); }

std::vector<double> face_areas(const TriangleMesh& mesh) {
  std::vector<double> a(mesh.faces.size());
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    const Face& t = mesh.faces[f];
    a[f] = triangle_area(mesh.positions[t[0]], mesh.positions[t[1]], mesh.positions[t[2]]);
  }
  return a;
}

double surface_area(const TriangleMesh& mesh) {
  double sum = 0;
  for (double a : face_areas(mesh)) sum += a;
  return sum;
}

double mean_edge_length(const TriangleMesh& mesh) {
  const std::vector<Edge> edges = unique_edges(mesh);
  if (edges.empty()) return 0;
  double sum = 0;
  for (const Edge& e : edges) sum += distance(mesh.positions[e[0]], mesh.positions[e[1]]);
  return sum / static_cast<double>(edges.size());
}

}  // namespace scanrig
