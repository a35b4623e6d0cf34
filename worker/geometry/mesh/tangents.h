#pragma once
// Per-vertex tangent frames for tangent-space normal maps, computed the MikkTSpace way (the
// convention glTF 2.0 prescribes for TANGENT and normalTexture; Mikkelsen, "Simulation of
// Wrinkled Surfaces Revisited", 2008):
//  - per triangle, T = dP/du and B = dP/dv from the triangle's positions and chart UVs (v up,
//    the chart's own convention: glTF's t = 1 - v, and glTF's normal-map "+Y up" is +v);
//  - at each corner both are projected onto the plane of the vertex normal, normalised, and
//    accumulated weighted by the corner angle (so a split of a triangle does not change them);
//  - a glTF vertex is a (position, UV) pair: corners sharing both share one frame, so the
//    frames are split at UV seams exactly where the glTF vertices are;
//  - the vertex's tangent is the accumulated T, Gram-Schmidt-orthogonalised against the normal
//    and normalised; its handedness w = +1 if cross(N, T) points along the accumulated B, else
//    -1, and a shader takes the bitangent as w * cross(N, T).
// Unlike the full MikkTSpace library, corners are not split by handedness within one vertex:
// a chart flattening (mesh/pelt_uv.h) has no mirrored triangles, and corner_tangents reports
// how many vertices had triangles of both handedness.
//
//   SCANRIG_ASSIGN_OR_RETURN(CornerTangents t, corner_tangents(mesh, normals));
//   Tangent at_corner = t.tangents[3 * f + k];
#include <cstdint>
#include <vector>

#include "core/status.h"
#include "mesh/triangle_mesh.h"

namespace scanrig {

/// A unit tangent orthogonal to its vertex normal and the bitangent's sign (glTF TANGENT).
struct Tangent {
  Vec3 direction{1, 0, 0};
  double handedness = 1;  ///< +1 or -1: bitangent = handedness * cross(normal, direction)
};

struct CornerTangents {
  std::vector<Tangent> tangents;  ///< 3 per face: corner k of face f at 3 f + k
  /// (position, UV) vertices whose triangles did not agree on the handedness (mirrored UVs).
  int64_t mixed_handedness_vertices = 0;
  /// Vertices whose triangles were all degenerate in 3D or in the chart: a tangent
  /// perpendicular to the normal was chosen.
  int64_t degenerate_vertices = 0;
};

/// Tangent frames of `mesh` (positions, faces, uvs + uv_faces) with `normals` (one unit normal
/// per position, e.g. control_vertex_normals). Errors: no chart, sizes or indices that do not
/// match.
StatusOr<CornerTangents> corner_tangents(const TriangleMesh& mesh,
                                         const std::vector<Vec3>& normals);

}  // namespace scanrig
