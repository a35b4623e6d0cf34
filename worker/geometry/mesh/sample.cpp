#include "mesh/sample.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "mesh/triangle_geometry.h"

namespace scanrig {

std::vector<SurfaceSample> sample_surface(const TriangleMesh& mesh, int64_t count, uint64_t seed) {
  std::vector<SurfaceSample> out;
  if (count <= 0 || mesh.faces.empty()) return out;
  std::vector<double> cdf(mesh.faces.size());
  double total = 0;
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    const Face& t = mesh.faces[f];
    total += triangle_area(mesh.positions[t[0]], mesh.positions[t[1]], mesh.positions[t[2]]);
    cdf[f] = total;
  }
  if (!(total > 0)) return out;

  std::mt19937_64 rng(seed);
  auto uniform01 = [&rng] { return static_cast<double>(rng() >> 11) * 0x1.0p-53; };  // [0, 1)
  out.resize(count);
  for (int64_t i = 0; i < count; ++i) {
    const double r = uniform01() * total;
    // First face whose cumulative area exceeds r: zero-area faces have an empty interval.
    auto it = std::upper_bound(cdf.begin(), cdf.end(), r);
    if (it == cdf.end()) --it;
    const int32_t f = static_cast<int32_t>(it - cdf.begin());
    const Face& t = mesh.faces[f];
    const double s = std::sqrt(uniform01());
    const double r2 = uniform01();
    const Vec3 bary{1 - s, s * (1 - r2), s * r2};
    const Vec3 a = mesh.positions[t[0]], b = mesh.positions[t[1]], c = mesh.positions[t[2]];
    SurfaceSample& smp = out[i];
    smp.face = f;
    smp.barycentric = bary;
    smp.position = bary.x * a + bary.y * b + bary.z * c;
    smp.face_normal = normalized(triangle_normal_scaled(a, b, c));
    if (mesh.has_normals()) {
      smp.normal = normalized(bary.x * mesh.normals[t[0]] + bary.y * mesh.normals[t[1]] +
                              bary.z * mesh.normals[t[2]]);
      if (squared_norm(smp.normal) == 0) smp.normal = smp.face_normal;
    } else {
      smp.normal = smp.face_normal;
    }
  }
  return out;
}

PointCloud to_point_cloud(const std::vector<SurfaceSample>& samples) {
  PointCloud cloud;
  cloud.positions.reserve(samples.size());
  cloud.normals.reserve(samples.size());
  for (const SurfaceSample& s : samples) {
    cloud.positions.push_back(s.position);
    cloud.normals.push_back(s.normal);
  }
  return cloud;
}

}  // namespace scanrig
