#pragma once
// Quality of a fitted control mesh against the mesh it started from (FitReport, tests).
#include "mesh/triangle_mesh.h"

namespace scanrig {

struct MeshQuality {
  double min_angle_deg = 0;       ///< smallest interior angle of any triangle
  double mean_min_angle_deg = 0;  ///< mean over triangles of each one's smallest angle
  int degenerate_triangles = 0;   ///< area below 1e-12 m^2 or smallest angle below 0.1 degree
  /// Triangles folded over their neighbours: the face normal points against the area-weighted
  /// mean normal of its edge neighbours (dot < 0), or has zero area. Robust to large overall
  /// deformation, but a mesh with sharp creases (a decimated statue) has some by itself.
  int folded_triangles = 0;
  /// Folded here but not in the reference: the flips a fit introduced.
  int flipped_triangles = 0;
  /// Triangles whose normal turned by more than 90 degrees from the reference mesh's.
  int reversed_vs_reference = 0;
  /// Area distortion against the reference, with both meshes scaled to unit total area:
  /// r_f = max(a_f / a0_f, a0_f / a_f); area-weighted mean and maximum (1 = no distortion).
  double mean_area_distortion = 1;
  double max_area_distortion = 1;
  /// UV stretch (area-weighted mean of max(s1, 1/s2), chart scaled to the surface's area; see
  /// UvChartStats) of this mesh and of the reference; both 0 when the mesh has no UVs. The
  /// triangles' UVs do not change in a fit, so the change is the 3D side's doing.
  bool has_uvs = false;
  double uv_stretch = 0;
  double reference_uv_stretch = 0;
};

/// Quality of `mesh` against `reference` (same faces, same vertex count: e.g. a fit's input).
MeshQuality measure_mesh_quality(const TriangleMesh& mesh, const TriangleMesh& reference);

}  // namespace scanrig
