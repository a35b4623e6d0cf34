#pragma once
// The scan's discrete medial surface (paper section 3.2), used to place ray landmarks: a click on
// a rendered view gives a ray, and the joint is the point of the ray closest to the medial
// surface.
//
// Voxelisation: the surface (mesh triangles, sampled at half-voxel spacing, or cloud points) is
// splatted into a grid, dilated by `closing_radius_voxels`, the outside is flood-filled from
// the grid's border, and the outside is dilated back by the same radius: a morphological
// closing, so holes a scanner leaves (under the arms, on the soles) up to about twice the
// radius do not let the outside leak in. Thinning: directional (6 sub-iterations) sequential
// removal of simple points (26-connected object, 6-connected background: topological numbers
// T26 = T6bar = 1), keeping surface isthmuses (T6bar >= 2) and curve ends (one neighbour) once
// they are two voxels deep, so sheets (trunk) and lines (limbs) survive, while noise bumps on the
// surface do not become medial branches.
#include <cstdint>
#include <vector>

#include "core/status.h"
#include "mesh/triangle_mesh.h"
#include "model/landmarks.h"

namespace scanrig {

struct MedialSurfaceSettings {
  double voxel_size_m = 0.01;     ///< the paper's 1 cm
  int closing_radius_voxels = 3;  ///< seals holes up to ~2 * radius voxels across
  /// Cap on the grid; a larger scan gets proportionally coarser voxels.
  int64_t max_voxels = 16'000'000;
  /// Cap on triangle samples, so a mesh of huge triangles cannot take unbounded time.
  int64_t max_samples = 200'000'000;
};

struct MedialSurface {
  double voxel_size_m = 0;          ///< as used (may exceed the setting on huge scans)
  int64_t solid_voxel_count = 0;    ///< voxels inside the closed scan
  std::vector<Vec3> voxel_centres;  ///< the medial voxels, m
};

/// From a mesh (preferred) or a point cloud; at least one must be non-null and non-empty.
StatusOr<MedialSurface> compute_medial_surface(const TriangleMesh* mesh, const PointCloud* cloud,
                                               const MedialSurfaceSettings& settings = {});

struct RayHit {
  Vec3 point;             ///< on the ray
  double distance_m = 0;  ///< closest approach of the ray to a medial voxel centre
  double t_m = 0;         ///< along the ray from its origin
};

/// The point on the ray (t >= 0) closest to the medial surface. Where the ray passes within a
/// voxel of the medial surface more than once (an arm in front of the trunk), the first such
/// place along the ray wins: that is what the user clicked on. FailedPrecondition if the medial
/// surface is empty.
StatusOr<RayHit> closest_point_on_ray(const MedialSurface& medial, const LandmarkRay& ray);

}  // namespace scanrig
