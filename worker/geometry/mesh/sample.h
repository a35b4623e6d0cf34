#pragma once
// Area-uniform random points on a mesh surface: the Metro-style distance of paper section 6.1
// samples both surfaces this way, and the fit (section 4) subsamples dense scans with it.
#include <cstdint>
#include <vector>

#include "mesh/triangle_mesh.h"

namespace scanrig {

struct SurfaceSample {
  Vec3 position;
  /// Interpolated vertex normal (renormalised) if the mesh has normals, else the face normal.
  Vec3 normal;
  Vec3 face_normal;  ///< geometric unit normal of the face
  int32_t face = -1;
  Vec3 barycentric;  ///< position = u a + v b + w c for face corners (a, b, c)
};

/// `count` points distributed uniformly by area: face f is chosen with probability
/// area(f) / total area, then a uniform point inside it (the square-root warp). Seeded with
/// std::mt19937_64 and an explicit 53-bit conversion (no std distributions), so the same seed
/// gives the same points on every platform. Degenerate faces are never chosen; a mesh of zero
/// area (or no faces) gives an empty result.
std::vector<SurfaceSample> sample_surface(const TriangleMesh& mesh, int64_t count, uint64_t seed);

/// The samples as a point cloud with normals.
PointCloud to_point_cloud(const std::vector<SurfaceSample>& samples);

}  // namespace scanrig
