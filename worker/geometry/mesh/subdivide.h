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
#include <functional>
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

/// A point on a mesh by face and barycentric weights of the face's corners (0, 1, 2).
struct SurfacePoint {
  int face = 0;
  Vec3 bary;
};

/// Splits edges at their midpoints, longest first and at most one per face per pass, until the
/// mesh has `target_faces` faces (a closed mesh gains 2 faces and 1 vertex per split; stops
/// early when no interior edge is left). Used to bring a control mesh to a wanted density
/// (model/makehuman_import.cpp) and to densify synthetic subjects (synth/). Skin weights and
/// normals are averaged; UVs, colours and scalars are dropped (recompute the chart after).
/// `marks`, if given, are carried exactly: each stays the same 3D point. `splittable`, if given,
/// picks the edges (by their two vertices) that may be split. Returns the splits.
int split_longest_edges(TriangleMesh* mesh, int64_t target_faces,
                        std::vector<SurfacePoint>* marks = nullptr,
                        const std::function<bool(int32_t, int32_t)>& splittable = {});

}  // namespace scanrig
