#pragma once
// Face and vertex normals. Vertex normals feed the normal-volume mapping (paper section 5) and
// the point-to-plane terms of the fit (section 4), so they are area-weighted: a sliver triangle
// does not tilt a vertex normal as much as a large neighbour does.
#include <vector>

#include "mesh/triangle_mesh.h"

namespace scanrig {

/// Unit normal of face f (counter-clockwise = outward); zero for a degenerate face.
Vec3 face_normal(const TriangleMesh& mesh, int32_t f);

/// Unit normals of all faces (zero for degenerate faces).
std::vector<Vec3> compute_face_normals(const TriangleMesh& mesh);

/// Area-weighted vertex normals: sum over incident faces of (b - a) x (c - a), normalised.
/// A vertex with no incident face (or only degenerate ones) gets the zero vector.
std::vector<Vec3> area_weighted_vertex_normals(const TriangleMesh& mesh);

/// Sets mesh.normals to area_weighted_vertex_normals(mesh).
void compute_vertex_normals(TriangleMesh& mesh);

}  // namespace scanrig
