#pragma once
// The fit stage (paper section 4; docs/pipeline.md, "fit"): the registered control mesh is deformed
// onto the scan as a shape-constrained deformable model (Eq. 10-12) driven by robust point
// matching with deterministic annealing (Eq. 13-18). Topology, UVs, skin and every other
// per-vertex attribute are kept; only positions (and normals) change.
//
//   FitSettings settings;                     // defaults: constrained RPM
//   SCANRIG_ASSIGN_OR_RETURN(FitResult r, fit(registered, scan, settings, control));
//   if (r.report.poor_fit) ...                // a report, not an error
//
// Algorithm (mode kRpm), per temperature T from T_init down to T_final:
//   1. candidates: for each vertex the k nearest scan points (kd-tree over a scan level whose
//      spacing is matched to sqrt(T), see `coarse_to_fine`) whose normal lies in the vertex
//      normal's half-space;
//   2. matches (Eq. 17) m_ij = exp(-|y_j - x_i|^2 / T), balanced by Sinkhorn iterations with a
//      slack column (a vertex may stay unmatched: over holes, far from the data) and a slack
//      row (a scan point takes at most a unit of match: sum_i m_ij <= 1), Eq. 14;
//   3. explicit Euler step of Eq. 18: x_i += dt (sum_j m_ij (y_j - x_i) + lambda (xbar_i - x_i))
//      with xbar_i the vertex's mean frame prediction (shape_model.h);
//   4. repeat 1-3 until the largest step is within `convergence_fraction * sqrt(T)`, then
//      T *= annealing_rate.
// Modes kIcp and kConstrainedIcp use the same loop with the single nearest half-space point
// (m = 1) and lambda = 0 (ICP) or lambda (constrained ICP) and no annealing (Fig. 7).
#include <cstdint>
#include <string>
#include <vector>

#include "core/progress.h"
#include "core/status.h"
#include "fit/mesh_quality.h"
#include "mesh/triangle_mesh.h"

namespace scanrig {

enum class FitMode {
  kRpm,             ///< constrained robust point matching with annealing (the paper's method)
  kIcp,             ///< each vertex to its nearest scan point, no shape constraint (Fig. 7a)
  kConstrainedIcp,  ///< nearest scan point plus the shape constraint (Fig. 7b)
};
const char* fit_mode_name(FitMode mode);  ///< "rpm", "icp", "cicp"
StatusOr<FitMode> parse_fit_mode(const std::string& name);

struct FitSettings {
  FitMode mode = FitMode::kRpm;
  /// Weight of the shape force against the data force (Eq. 11-12). Larger keeps the template's
  /// local shape and parameterisation more rigidly (smoother fit, less detail); smaller follows
  /// the data more closely and lets noise and holes distort the mesh. Ignored by kIcp.
  double lambda = 1.0;
  /// RPM: lambda decreases with log T from `lambda` at T_init to final_lambda_fraction x lambda
  /// at T_final (a stiff model while matches are fuzzy, more detail once they are sharp).
  /// 1 = constant.
  double final_lambda_fraction = 0.15;
  /// Candidate scan points per vertex (the k-nearest restriction of section 4.2). More makes
  /// the matching fuzzier at high T and costs proportionally more per iteration.
  int k_nearest = 8;
  /// Explicit Euler step dt (dimensionless: forces are displacements). dt * (1 + lambda) <= 1
  /// keeps every step inside the segment to the target; larger oscillates, smaller is slower.
  double step_size = 0.5;
  /// T <- annealing_rate * T between temperatures. Closer to 1 is more careful and slower.
  double annealing_rate = 0.4;
  /// T_init, m^2. 0 = automatic: the largest squared distance from an initial vertex to its
  /// nearest scan point (section 4.2), capped at max_initial_temperature_m2.
  double initial_temperature_m2 = 0;
  /// Cap on the automatic T_init, m^2 (default (10 cm)^2). A scan farther than this from the
  /// registered model is not chased across space: the fit reports a poor fit instead.
  double max_initial_temperature_m2 = 0.01;
  /// T_final, m^2: the tolerance of the final model, (1 mm)^2 in the paper.
  double final_temperature_m2 = 1e-6;
  /// Convergence at a temperature: largest vertex step <= convergence_fraction * sqrt(T).
  double convergence_fraction = 0.15;
  /// A vertex prefers its slack (unmatched) when its nearest candidate is farther than
  /// slack_distance_factor * max(sqrt(T), scan spacing). Smaller rejects outliers and
  /// wrong-surface matches harder but lets more vertices lose their data force.
  double slack_distance_factor = 10.0;
  /// Once sqrt(T) is below the scan's sample spacing, the data force's component along the
  /// scan's tangent plane (at each matched point) is scaled by this: vertices settle onto the
  /// surface between samples instead of onto the samples (point-to-plane). 1 = point-to-point
  /// throughout; 0 leaves tangential motion to the shape force alone.
  double tangential_weight = 0.5;
  /// Sinkhorn balancing sweeps (row then column normalisation) per match update.
  int sinkhorn_iterations = 4;
  /// Match only scan points with dot(n_point, n_vertex) > min_normal_dot (0 = the half-space of
  /// section 4.2). Ignored when the scan has no normals and none could be estimated.
  double min_normal_dot = 0.0;
  /// Match against a voxel-averaged scan whose spacing follows sqrt(T) at high temperatures, so
  /// that the k candidates span the current matching region (a dense scan's k nearest points
  /// would otherwise all lie within a few millimetres). The full scan is used once sqrt(T) is
  /// near its own spacing. Off: always the full scan.
  bool coarse_to_fine = true;
  /// Scan-side candidates: each point of a coarse scan level (at most 2 points per vertex) is
  /// also offered to its nearest vertex, so that scan regions outside every vertex's k nearest
  /// points still attract the mesh at high T (the all-neighbours assignment of section 4.2).
  bool coverage = true;
  /// Fold guard (constrained modes): a step that folds a triangle over its neighbours, or
  /// leaves it with an angle below the floor (min_angle_fraction) or a zero area, is halved
  /// (twice) and then withheld for the vertices around that triangle, so the fitted mesh has no
  /// new flipped or degenerate triangles. Costs a pass over the faces per iteration. Plain ICP
  /// stays the unguarded baseline of Fig. 7a.
  bool fold_guard = true;
  /// Angle floor of the fold guard: this fraction of the input's smallest triangle angle (and
  /// never below 0.12 degree, the degenerate threshold). 0.55 keeps a template's mesh quality
  /// (at least half its smallest angle, with a margin); a model that must shear strongly to reach
  /// the scan (a sphere onto a head, Fig. 7) needs 0, else its triangles lock at the floor.
  double min_angle_fraction = 0.55;
  /// The smallest triangle angle the floor is a fraction of, degrees: the template's, so that
  /// the fitted mesh keeps at least half the template's quality even where the registration
  /// sheared triangles below it (run_pipeline passes the template's). 0 = the input's own.
  /// Triangles that start below the floor may not get worse.
  double reference_min_angle_deg = 0;
  /// RPM: after annealing, iterations of surface refinement. The vertex-to-point matching puts
  /// the vertices on the scan, but a piecewise-flat mesh with its vertices on a curved surface
  /// lies inside it between them (on a 5 cm limb with 4 cm edges, about 2 mm at face centres).
  /// Refinement instead matches every scan point (of a level with about 10 points per face) to
  /// its closest point on the mesh and moves the face's vertices along the face normal by the
  /// barycentric-weighted mean residual: at convergence sum_j b_ij r_j = 0 per vertex, the
  /// stationary point of the point-to-surface least squares, and the mesh straddles the scan.
  /// Points farther than the final slack distance or facing away are ignored (outliers, the
  /// other side of a thin part). 0 = off (the paper's vertex-only fit).
  int surface_refine_iterations = 6;
  /// Iteration limits: per temperature, and in total (all modes).
  int max_iterations_per_temperature = 40;
  int max_iterations = 400;
  /// Wall-clock limit for the whole fit, seconds (0 = none). Hitting it returns the current mesh
  /// with termination kTimeLimit.
  double time_limit_s = 0;
  /// Worker threads for the per-vertex matching (1 or 2 pay on this project's machines).
  int threads = 2;
  /// poor_fit is set when the final mean vertex-to-scan distance exceeds this, m, or fewer than
  /// half the vertices end up matched.
  double poor_fit_distance_m = 0.01;

  Status validate() const;
};

enum class FitTermination { kConverged, kIterationLimit, kTimeLimit, kCancelled };
const char* fit_termination_name(FitTermination t);

/// One annealing temperature (or, for the ICP modes, the one pseudo-temperature).
struct FitTemperatureReport {
  double temperature_m2 = 0;
  int iterations = 0;
  bool converged = false;
  double data_energy_m2 = 0;    ///< Eq. 13: sum_ij m_ij |y_j - x_i|^2 at the last iteration
  double shape_energy_m2 = 0;   ///< Eq. 10 (times lambda)
  double entropy_term_m2 = 0;   ///< Eq. 15: T sum_ij m_ij (log m_ij - 1)
  double largest_step_m = 0;    ///< of the last iteration
  double matched_fraction = 0;  ///< mean over vertices of sum_j m_ij (1 - slack)
  double scan_spacing_m = 0;    ///< spacing of the scan level matched against
};

/// Vertex-to-scan distances: each vertex to its nearest scan point, m.
struct FitDistances {
  double mean_m = 0;
  double rms_m = 0;
  double max_m = 0;
};

struct FitReport {
  FitMode mode = FitMode::kRpm;
  FitTermination termination = FitTermination::kConverged;
  std::string message;
  int iterations = 0;
  double initial_temperature_m2 = 0;
  double final_temperature_m2 = 0;  ///< the last temperature reached
  std::vector<FitTemperatureReport> temperatures;
  FitDistances initial_distances;
  FitDistances final_distances;
  double matched_fraction = 0;  ///< at the end (see FitTemperatureReport)
  int scan_points = 0;
  double scan_spacing_m = 0;  ///< estimated spacing of the full scan
  int scan_levels = 0;        ///< coarse-to-fine levels built
  /// Shape model bookkeeping (boundary faces etc.).
  int faces_with_substitute_frame = 0;
  int faces_without_frame = 0;
  MeshQuality input_quality;   ///< of the input against itself (min angle, UV stretch)
  MeshQuality output_quality;  ///< of the fitted mesh against the input
  /// Surface refinement (FitSettings::surface_refine_iterations): iterations run, scan points
  /// per iteration and the RMS point-to-mesh residual of the used points before and after, m.
  int surface_refine_iterations = 0;
  int surface_refine_points = 0;
  double surface_refine_rms_before_m = 0;
  double surface_refine_rms_after_m = 0;
  double surface_refine_seconds = 0;
  /// Vertex steps the fold guard shrank or withheld, summed over iterations.
  int64_t guarded_vertex_steps = 0;
  bool poor_fit = false;
  std::string poor_fit_reason;
  double setup_seconds = 0;  ///< scan levels, kd-trees, shape model
  double total_seconds = 0;
};

struct FitResult {
  TriangleMesh mesh;  ///< the input with fitted positions and recomputed normals
  FitReport report;
};

/// Fits `model` (the registered control mesh; its shape is the default local shape) to `scan`.
/// Scan normals are used when present (one per point); otherwise they are estimated from the
/// points' neighbourhoods and oriented away from the scan's centroid. Errors: invalid settings,
/// an invalid or empty model or scan (InvalidArgument); Cancelled is never returned -- a fired
/// stop token ends the fit with termination kCancelled and the mesh reached so far.
StatusOr<FitResult> fit(const TriangleMesh& model, const PointCloud& scan,
                        const FitSettings& settings, const StageControl& control = {});

/// A scan given as a mesh: its vertices with area-weighted vertex normals.
PointCloud scan_from_mesh(const TriangleMesh& scan_mesh);

}  // namespace scanrig
