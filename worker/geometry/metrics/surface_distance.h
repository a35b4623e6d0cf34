#pragma once
// Metro-style surface-to-surface distances (paper section 6.1, Eq. 22-23; docs/pipeline.md,
// "evaluate"):
//   mean(S1, S2) = (1/|S1|) Int_S1 d(x, S2) dx,   RMS(S1, S2) = sqrt((1/|S1|) Int_S1 d(x, S2)^2 dx)
// estimated from area-uniform samples on S1 with the exact point-to-triangle distance to S2,
// in both directions, plus the maximum (Hausdorff) and a per-vertex error for a heat map.
//
//   MetricReport r = *evaluate(reconstructed, scan, MetricSettings{});
//   printf("%.3f mm\n", r.forward.mean_m * 1e3);
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/progress.h"
#include "core/status.h"
#include "mesh/triangle_mesh.h"

namespace scanrig {

class ClosestPointIndex;  // metrics/closest_point_index.h

struct MetricSettings {
  /// Samples per direction, fixed. 0 (the default) sizes the count by the precision asked for
  /// (target_relative_error), or by the density rule below with `precise`.
  int64_t samples = 0;
  /// Sequential sampling (samples = 0, precise off): rounds of fresh stratified samples until
  /// the confidence bound of both the mean and the RMS is below this fraction of the estimate
  /// (or below absolute_error_floor_m); cost grows as 1 / target^2. 0.009 keeps them within 1 %
  /// of a dense reference: a reference of n_ref samples adds its own error, sqrt(n / n_ref) of
  /// ours (under 0.3 of it against 5M samples, 0.1 against 32M), so the difference's bound is
  /// at most 0.009 * sqrt(1 + 0.3^2) < 1 %. Measured against `precise` (5-7M samples per
  /// direction), on every level of a 500k-triangle synthetic subject and of a 140k-triangle
  /// statue: at most 0.42 % apart, with 2.5 and 1.7 times fewer samples than 0.005 took.
  double target_relative_error = 0.009;
  /// Width of the bound in standard errors (3: 99.7 % two-sided under the CLT). The bound uses
  /// the i.i.d. variance, which over-covers the stratified estimate.
  double confidence_z = 3;
  /// A bound under this many metres is good enough whatever the estimate (identical surfaces).
  double absolute_error_floor_m = 1e-7;
  /// Samples of the first sequential round; later rounds are sized from its variance.
  int64_t initial_samples = 131'072;
  /// Today's fixed density instead of sequential sampling: max(min_samples, samples_per_face x
  /// the face count of the larger mesh), at most max_samples. Slower, for reference figures.
  bool precise = false;
  /// Metro's default density (about 10 samples per face of the larger mesh) for `precise`.
  double samples_per_face = 10;
  /// Floor of the `precise` count, so small meshes still give 1 %-accurate means.
  int64_t min_samples = 1'000'000;
  /// Ceiling of the `precise` count and of sequential sampling (memory: none, time: about
  /// 0.2 s per million on 2 cores).
  int64_t max_samples = 20'000'000;
  /// Also measure S2 -> S1 (the Hausdorff distance needs both).
  bool both_directions = true;
  /// Fill MetricReport::vertex_error_m (distance of every vertex of S1 to S2).
  bool per_vertex_error = true;
  /// Seed of the sample positions; the same seed gives the same report.
  uint64_t seed = 1;
  /// Worker threads; 0 = all hardware threads.
  int threads = 0;

  Status validate() const;
};

/// One direction, S_from -> S_to.
struct DirectionalDistance {
  int64_t samples = 0;
  double area_m2 = 0;  ///< of S_from
  double mean_m = 0;   ///< Eq. 22
  double rms_m = 0;    ///< Eq. 23
  double max_m = 0;    ///< the largest sampled distance (one-sided Hausdorff)
  /// Half-widths of the confidence intervals (confidence_z standard errors) of mean_m and
  /// rms_m from the samples' own spread: the Monte-Carlo error the figures carry.
  double mean_bound_m = 0;
  double rms_bound_m = 0;
  int rounds = 0;  ///< sampling rounds (1 for a fixed count)
  /// Share of S_from's area within 1 mm / 5 mm of S_to. Scan -> reconstruction, this is the
  /// coverage: how much of the scan the reconstruction explains to that tolerance.
  double within_1mm_fraction = 0;
  double within_5mm_fraction = 0;
  /// Share of S_from's area whose closest point on S_to lies on S_to's boundary: surface over a
  /// hole of S_to (a scan's unscanned base, an occluded patch), where S_to has no data to
  /// measure against. 0 when S_to is closed. Forward direction only (S2's boundary).
  double over_holes_fraction = 0;
};

/// One labelled region of S2 (mesh/regions.h), S2 -> S1.
struct RegionDistance {
  int32_t region = 0;        ///< SurfaceRegion
  double area_fraction = 0;  ///< of S2's area
  DirectionalDistance backward;
};

struct MetricReport {
  DirectionalDistance forward;  ///< S1 -> S2 (the paper's tables: reconstruction -> scan)
  /// S1 -> S2 over the part of S1 that S2 observes: the samples whose closest point on S2 is
  /// not on S2's boundary (Turk & Levoy's rule for range-image alignment, "Zippered polygon
  /// meshes from range images", 1994: a closest point on the boundary pairs with surface the
  /// scanner did not see). From the same samples as `forward`; equal to it when S2 is closed.
  /// A reconstruction closes a scan's holes (it is a closed surface); its distance to the hole's
  /// rim measures the hole, not the reconstruction, and `forward.over_holes_fraction` says how
  /// much of S1 that is.
  DirectionalDistance forward_observed;
  DirectionalDistance backward;  ///< S2 -> S1 (empty unless both_directions)
  /// S2 -> S1 split by S2's region labels (a "region" vertex scalar on S2, mesh/regions.h):
  /// one entry per label present; empty when S2 is unlabelled or !both_directions. From the
  /// same samples as `backward`.
  std::vector<RegionDistance> backward_by_region;
  double hausdorff_m = 0;  ///< max(forward.max_m, backward.max_m)
  /// Distance of each vertex of S1 to S2 (heat map); empty unless per_vertex_error.
  std::vector<double> vertex_error_m;
  int64_t samples_per_direction = 0;  ///< the larger direction's count actually used
  int threads = 0;
  double build_seconds = 0;       ///< acceleration structures
  double query_seconds = 0;       ///< sampling + distance queries, both directions
  double samples_per_second = 0;  ///< both directions' samples / query_seconds (wall)
  /// CPU time of the queries summed over threads: samples / query_cpu_seconds is the per-core
  /// rate, which on a shared machine says more than the wall-clock rate.
  double query_cpu_seconds = 0;
};

/// evaluate() of many S1 (a scan's reconstructed levels) against one S2 (the scan): S2's
/// acceleration structure and area table are built once and shared by every call. S2 must
/// outlive the evaluator. Calls are const and may run concurrently.
///
///   SCANRIG_ASSIGN_OR_RETURN(SurfaceDistanceEvaluator to_scan,
///                            SurfaceDistanceEvaluator::create(scan));
///   for (const TriangleMesh& level : levels) report = *to_scan.evaluate(level, settings);
class SurfaceDistanceEvaluator {
 public:
  static StatusOr<SurfaceDistanceEvaluator> create(const TriangleMesh& s2);
  SurfaceDistanceEvaluator(SurfaceDistanceEvaluator&&) noexcept;
  SurfaceDistanceEvaluator& operator=(SurfaceDistanceEvaluator&&) noexcept;
  ~SurfaceDistanceEvaluator();

  StatusOr<MetricReport> evaluate(const TriangleMesh& s1, const MetricSettings& settings = {},
                                  const StageControl& control = {}) const;

  double build_seconds() const;  ///< of S2's structures, once
  /// S2's closest-point index, for other queries against the same scan (built once, here).
  const ClosestPointIndex& index() const;

 private:
  struct Impl;
  explicit SurfaceDistanceEvaluator(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

/// Distances between S1 and S2 (a one-off SurfaceDistanceEvaluator). Fails (InvalidArgument) on
/// an empty or invalid mesh, bad settings or bad region labels on S2; Cancelled if
/// `control.stop` fires.
StatusOr<MetricReport> evaluate(const TriangleMesh& s1, const TriangleMesh& s2,
                                const MetricSettings& settings = {},
                                const StageControl& control = {});

/// Area-uniform samples on `mesh`: `count` points, each triangle receiving floor or ceil of its
/// area share (systematic sampling, so the estimate is stratified), uniform inside the
/// triangle. `faces` (optional) gets the triangle of each sample. Deterministic in `seed`.
std::vector<Vec3> sample_surface_uniform(const TriangleMesh& mesh, int64_t count, uint64_t seed,
                                         std::vector<int32_t>* faces = nullptr);

/// Colours `mesh` by `vertex_error_m` (blue 0 -> green -> red at `max_error_m`; 0 = the
/// largest value) and stores the values as mesh.scalars["error_m"]. For a PLY heat map.
Status color_by_error(TriangleMesh& mesh, const std::vector<double>& vertex_error_m,
                      double max_error_m = 0);

/// The metric table row as text: "mean 0.123 mm  RMS 0.456 mm  max 1.234 mm" per direction.
std::string format_metric_report(const MetricReport& report);

}  // namespace scanrig
