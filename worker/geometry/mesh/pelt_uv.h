#pragma once
// Pelt UV layout: cut a closed genus-0 mesh to a disk along a tree of seams and flatten it into
// one chart (docs/pipeline.md, "The three layers", layer 3: the displacement map lives in this
// chart; paper section 5).
//
// Three steps, each usable on its own:
//   1. seam_tree():        shortest paths on the edge graph (Dijkstra) joined into one tree,
//                          with a per-vertex penalty that steers seams to hidden sides;
//   2. cut_along_seams():  seam-aware UV indexing (one 3D vertex may get several UV vertices),
//                          checked to be a disk (Euler characteristic 1, one boundary loop);
//   3. flatten_disk():     a real parameterisation. LSCM (free boundary, two pinned vertices;
//                          Levy et al. 2002, in the Dirichlet-minus-area form of Mullen et al.
//                          2008) and a mean-value Tutte map onto a circle (Floater 2003; always
//                          injective) each start ARAP local/global iterations (Liu et al. 2008),
//                          once with a backtracking step that never adds a flipped triangle and
//                          once plain. Every run keeps its lowest-energy iterate that is
//                          injective (no flipped triangle, no boundary crossing), so the result
//                          never flips or overlaps (the Tutte start itself qualifies); the run
//                          with the lowest mean stretch wins. Then the chart is rotated to its
//                          smallest bounding square and packed into [0,1]^2.
//
//   4. every injective ARAP result is refined by minimising the symmetric Dirichlet energy
//      sum A (|J|^2 + |J^-1|^2) with projected Newton; the line search never crosses zero
//      area and a boundary barrier keeps the boundary from crossing itself (Smith & Schaefer
//      2015, "Bijective parameterization with free boundaries"). ARAP alone stalls against
//      boundary overlaps on the coarse makehuman proxy (kept an early iterate, max stretch
//      ~2e4); the refinement brings it to ~4.
//
// The body-specific choice of seam end points (hands, feet, head) is in model/template.h.
#include <array>
#include <string>
#include <vector>

#include "core/status.h"
#include "mesh/triangle_mesh.h"

namespace scanrig {

/// Quality of a UV chart.
struct UvChartStats {
  int chart_count = 0;         ///< connected components of the UV faces (through shared UVs)
  int flipped_triangles = 0;   ///< faces whose UV triangle has non-positive signed area
  int boundary_crossings = 0;  ///< pairs of UV boundary edges that intersect (global overlap)
  /// Area-weighted mean and max of the singular-value stretch max(s1, 1/s2) over triangles,
  /// with the chart scaled to the surface's total area (1 = isometric).
  double mean_stretch = 0;
  double max_stretch = 0;
  /// Fraction of [0,1]^2 covered by the chart.
  double uv_area_fraction = 0;
};

using Edge = std::array<int32_t, 2>;

struct SeamTreeSettings {
  /// Edge cost = length * (1 + penalty_weight * mean vertex penalty of its two ends). Higher
  /// values follow the preferred (hidden) side more closely at the price of longer seams.
  double penalty_weight = 8.0;
  Status validate() const;
};

/// A tree of seam edges: first the shortest path trunk[0] -> trunk[1], then every vertex of
/// `branches` in order joined by its shortest path to the nearest vertex already on the tree
/// (so the union stays a tree). `vertex_penalty` is empty or one value in [0, 1] per vertex.
/// Fails if the mesh graph is disconnected between the chosen vertices.
StatusOr<std::vector<Edge>> seam_tree(const TriangleMesh& mesh, std::array<int32_t, 2> trunk,
                                      const std::vector<int32_t>& branches,
                                      const std::vector<double>& vertex_penalty,
                                      const SeamTreeSettings& settings = {});

/// The mesh cut open along the seams, as UV indexing.
struct CutMesh {
  std::vector<int32_t> uv_vertex_to_vertex;  ///< 3D vertex of each UV vertex
  std::vector<Face> uv_faces;                ///< per face, corners as UV vertex ids
  std::vector<int32_t> boundary_loop;        ///< UV vertex ids, counter-clockwise
  int euler_characteristic = 0;              ///< V - E + F of the cut mesh (1 for a disk)
};

/// Cuts along `seams` (edges of the mesh). Fails unless the result is a disk: every seam is a
/// mesh edge, the mesh is edge-manifold, the cut surface has Euler characteristic 1 and exactly
/// one boundary loop.
StatusOr<CutMesh> cut_along_seams(const TriangleMesh& mesh, const std::vector<Edge>& seams);

struct PeltSettings {
  /// Maximum ARAP local/global iterations per start (LSCM and Tutte). Each costs one sparse
  /// back-substitution; 1000-vertex templates converge in a few hundred.
  int arap_iterations = 400;
  /// ARAP stops when the relative energy decrease of an iteration falls below this.
  double arap_relative_tolerance = 1e-7;
  /// Smallest fraction of an ARAP step tried by the backtracking that keeps the chart
  /// injective; below it the iterations stop.
  double min_step = 1.0 / 1024;
  /// Projected-Newton iterations of the symmetric Dirichlet refinement run on each injective
  /// ARAP result (0 disables it). Each costs one sparse factorisation; templates converge in
  /// a few dozen.
  int refine_iterations = 200;
  /// The refinement stops when the relative energy decrease of an iteration falls below this.
  double refine_relative_tolerance = 1e-6;
  /// Range of the refinement's boundary barrier as a fraction of the mean boundary edge
  /// length: a boundary vertex nearer than this to another boundary edge is pushed away.
  /// Larger keeps the seams' two sides further apart in UV; 0 disables it (the line search
  /// still rejects crossings, but then often stalls against them).
  double boundary_barrier_fraction = 0.5;
  /// Empty border kept on each side of [0,1]^2 (texels for filtering and mip-mapping).
  double margin = 0.01;
  Status validate() const;
};

struct PeltReport {
  /// The winning run: "lscm+arap", "tutte+arap", or either with "(unguarded)".
  std::string method;
  int arap_iterations = 0;
  /// The iterate kept: the lowest-energy one without flips or boundary crossings.
  int best_iteration = 0;
  /// ARAP steps shortened so that no triangle flips.
  int guarded_steps = 0;
  /// Why ARAP stopped: "converged", "iteration limit", or "injectivity guard" (even a step of
  /// min_step would have flipped a triangle).
  std::string termination;
  /// Starts that were not usable and why (e.g. "lscm start is not injective").
  std::string notes;
  double arap_energy = 0;  ///< sum over faces of area * |J - R|_F^2 of the ARAP iterate (m^2)
  /// Symmetric Dirichlet refinement of the winner: iterations, why it stopped ("converged",
  /// "iteration limit", "line search", or "not run") and how many steps were shortened
  /// because the boundary would have crossed itself.
  int refine_iterations = 0;
  std::string refine_termination;
  int crossing_backtracks = 0;
  UvChartStats stats;
  double seconds = 0;
};

/// Flattens a disk: fills `uvs` (one per UV vertex of `cut`, in [margin, 1-margin]^2).
StatusOr<PeltReport> flatten_disk(const TriangleMesh& mesh, const CutMesh& cut,
                                  std::vector<Vec2>* uvs, const PeltSettings& settings = {});

/// cut_along_seams + flatten_disk, writing mesh->uvs and mesh->uv_faces.
StatusOr<PeltReport> pelt_uv(TriangleMesh* mesh, const std::vector<Edge>& seams,
                             const PeltSettings& settings = {});

/// Charts, flips, boundary crossings and stretch of mesh.uvs / mesh.uv_faces. A mesh without
/// UVs gives chart_count 0.
UvChartStats uv_chart_stats(const TriangleMesh& mesh);

}  // namespace scanrig
