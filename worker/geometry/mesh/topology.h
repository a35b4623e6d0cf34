#pragma once
// Mesh topology on flat arrays: edges, edge-face adjacency, boundaries, manifoldness,
// components, Euler characteristic and genus.
//
// Why not OpenMesh here: scans arrive non-manifold (fragmented busts, bowtie vertices, edges
// shared by three triangles), and OpenMesh's half-edge kernel refuses such faces on insertion,
// so it cannot *report* on them. These queries work on any index-valid mesh (run
// validate_mesh first) in O(F log valence). mesh/openmesh_adapter.h is for the algorithms that
// need a half-edge structure on an already-manifold mesh.
//
// Conventions: half-edge h = 3 f + k runs from faces[f][k] to faces[f][(k + 1) % 3].
#include <array>
#include <cstdint>
#include <vector>

#include "mesh/triangle_mesh.h"

namespace scanrig {

/// An undirected edge, e[0] < e[1].
using Edge = std::array<int32_t, 2>;

/// Unique edges and their incident faces.
struct EdgeTopology {
  std::vector<Edge> edges;  ///< sorted by (e[0], e[1])
  /// face_edges[f][k] is the edge of half-edge 3f+k, i.e. of faces[f][k] -> faces[f][(k+1)%3].
  std::vector<std::array<int32_t, 3>> face_edges;
  /// Half-edges of edge e are edge_halfedges[edge_offsets[e] .. edge_offsets[e+1]), in face
  /// order. One for a boundary edge, two for an interior manifold edge, more if non-manifold.
  std::vector<int32_t> edge_offsets;
  std::vector<int32_t> edge_halfedges;

  int32_t edge_count() const { return static_cast<int32_t>(edges.size()); }
  int32_t incident_face_count(int32_t e) const { return edge_offsets[e + 1] - edge_offsets[e]; }
};

/// Builds the edge table. Precondition: every face index is in [0, vertex_count).
EdgeTopology build_edge_topology(const TriangleMesh& mesh);

/// Just the unique edges (sorted), cheaper when adjacency is not needed.
std::vector<Edge> unique_edges(const TriangleMesh& mesh);

/// Edges with exactly one incident face (indices into topology.edges).
std::vector<int32_t> boundary_edges(const EdgeTopology& topology);

/// Boundary loops as vertex sequences, each following the orientation of the faces beside it
/// (so a hole in a counter-clockwise mesh is walked clockwise seen from outside). At a
/// non-manifold boundary vertex the walk takes any unused boundary edge; a chain that cannot
/// close (only at non-manifold edges) is still returned, as an open sequence.
std::vector<std::vector<int32_t>> boundary_loops(const TriangleMesh& mesh,
                                                 const EdgeTopology& topology);

enum class Connectivity {
  kSharedVertex,  ///< faces touching at a single vertex (bowtie) are one component
  kSharedEdge,    ///< faces are joined only across edges
};

struct ComponentLabels {
  int32_t count = 0;
  std::vector<int32_t> face_component;  ///< per face, in [0, count)
  /// Per vertex; -1 for a vertex no face uses. With kSharedEdge a vertex where two components
  /// touch gets the label of its first face.
  std::vector<int32_t> vertex_component;
  std::vector<int32_t> faces_per_component;  ///< size count
};

/// Connected components, labelled in order of their first face.
ComponentLabels connected_components(const TriangleMesh& mesh,
                                     Connectivity connectivity = Connectivity::kSharedVertex);

/// Vertices whose incident faces do not form a single fan (edge-connected around the vertex):
/// the bowtie case. Vertices with no faces are not listed.
std::vector<int32_t> non_manifold_vertices(const TriangleMesh& mesh);

/// Everything above in one pass, for reports and validation of templates and scans.
struct TopologyReport {
  int64_t vertex_count = 0;  ///< all positions
  int64_t face_count = 0;
  int64_t edge_count = 0;
  int64_t isolated_vertex_count = 0;  ///< positions no face uses
  int64_t boundary_edge_count = 0;
  int64_t boundary_loop_count = 0;
  int64_t non_manifold_edge_count = 0;    ///< edges with more than two faces
  int64_t non_manifold_vertex_count = 0;  ///< bowtie vertices, see non_manifold_vertices
  /// Interior edges that both faces traverse in the same direction (flipped neighbours).
  int64_t inconsistent_orientation_edge_count = 0;
  int64_t component_count = 0;  ///< shared-vertex connectivity
  /// V - E + F over all positions (an isolated vertex adds 1, as in most tools).
  int64_t euler_characteristic = 0;
  /// Total genus from chi = 2C - 2g - B (C components, B boundary loops), over the mesh without
  /// its isolated vertices. -1 when the mesh is not an oriented manifold, where genus is
  /// undefined.
  int64_t genus = -1;

  bool edge_manifold() const { return non_manifold_edge_count == 0; }
  bool vertex_manifold() const { return non_manifold_vertex_count == 0; }
  bool manifold() const { return edge_manifold() && vertex_manifold(); }
  bool closed() const { return boundary_edge_count == 0; }
  bool consistently_oriented() const { return inconsistent_orientation_edge_count == 0; }
  bool closed_manifold() const { return manifold() && closed(); }
};

/// Precondition: validate_mesh(mesh) passed (indices in range).
TopologyReport analyze_topology(const TriangleMesh& mesh);

}  // namespace scanrig
