#pragma once
// Structural validation of meshes and point clouds that came from outside (files, clients).
#include "core/status.h"
#include "mesh/triangle_mesh.h"

namespace scanrig {

/// Caps on untrusted geometry. Defaults are generous for a full-body scan (a 10-million-triangle
/// scan is ~5x the densest booth capture) yet keep memory bounded (~2 GiB at the caps).
struct GeometryLimits {
  int64_t max_vertices = 20'000'000;
  int64_t max_faces = 40'000'000;
  /// Largest absolute coordinate in metres; a person fits in a 10 m box whatever the units
  /// mistake, and this rejects absurd values (1e30) that would poison every later stage.
  double max_abs_coordinate_m = 1000.0;
};

/// Checks array sizes agree, indices are in range, coordinates finite and within limits, the
/// mesh is not empty and no face repeats a vertex. The message names the first offender.
Status validate_mesh(const TriangleMesh& mesh, const GeometryLimits& limits = {});

/// Same for a point cloud: non-empty, finite, within limits, normals (if any) one per point.
Status validate_point_cloud(const PointCloud& cloud, const GeometryLimits& limits = {});

}  // namespace scanrig
