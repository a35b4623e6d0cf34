#pragma once
// 1-to-4 midpoint subdivision: the level-of-detail hierarchy of paper section 5 (levels 0-4 of
// the control mesh) and the synthetic subjects' densification both use it.
//
// Every new vertex is the midpoint of one edge of the parent mesh, and every per-vertex
// attribute is carried: normals (average, renormalised), colours (average), named scalars
// (average), skin weights (average, keep the 4 largest, renormalise). UVs are subdivided in
// their own index space (uv_faces), so a seam edge -- one 3D edge with two UV edges -- gets two
// UV midpoints and the chart stays cut where it was.
//
// Numbering, relied on by reconstruct/ and map/:
//   * vertices 0..V-1 are the parent's, unchanged; vertex V + e is the midpoint of edge e of
//     build_edge_topology(parent) (edges sorted by (lower, upper) vertex index);
//   * face f's children are faces 4f .. 4f+3: with corners (a, b, c) and midpoints
//     ab, bc, ca they are (a, ab, ca), (b, bc, ab), (c, ca, bc) and the middle (ab, bc, ca).
//     Orientation is preserved.
//   * UVs 0..U-1 are the parent's; UV U + j is the midpoint of the j-th UV edge (UV edges
//     sorted like vertex edges, in UV index space).
// Counts: V' = V + E, F' = 4F, exactly.
#include <vector>

#include "mesh/topology.h"
#include "mesh/triangle_mesh.h"

namespace scanrig {

/// Where the new vertices of one subdivision step came from.
struct SubdivisionStep {
  int32_t parent_vertex_count = 0;
  int32_t parent_face_count = 0;
  /// For each new vertex V + i: the parent edge (two parent vertex indices) it is the midpoint
  /// of. Size = E of the parent.
  std::vector<Edge> edge_of_new_vertex;
};

/// One level of 1-to-4 subdivision. Precondition: validate_mesh(mesh) passed.
TriangleMesh subdivide_once(const TriangleMesh& mesh, SubdivisionStep* step = nullptr);

/// `levels` levels (0 returns a copy). If `steps` is given it receives one entry per level.
TriangleMesh subdivide(const TriangleMesh& mesh, int levels,
                       std::vector<SubdivisionStep>* steps = nullptr);

}  // namespace scanrig
