#pragma once
// The job's poor-fit verdict: does the avatar explain the scan? A fit can converge and still
// leave a robe, a cloak or a prop outside every normal volume, which the displacement map then
// silently drops; the verdict says so from what was measured: the judged level's coverage
// (share of the scan's area within 1 / 5 mm of the reconstruction), its mean and RMS error in
// both directions, and the share of the scan's area outside every normal volume.
//
//   FitVerdict v = judge_fit(settings.verdict, level_metrics, mapped.report, fitted.report);
//   if (v.poor_fit) printf("POOR FIT: %s\n", v.reason.c_str());
#include <string>

#include "core/status.h"

namespace scanrig {

struct FitReport;
struct MapReport;
struct MetricReport;

/// JSON section "verdict". A threshold of 0 is not checked.
struct VerdictSettings {
  /// The uniform level judged (the paper's tables quote level 3); the finest level evaluated
  /// when it is lower.
  int level = 3;
  /// Least share of the scan's area within 5 mm of the judged level (scan -> reconstruction).
  /// A good fit of a clean scan covers > 99 %; below 95 % whole parts of the scan are missing.
  double min_coverage_5mm = 0.95;
  /// Least share within 1 mm; 0 = not checked (noisy scanners put 10-20 % beyond 1 mm).
  double min_coverage_1mm = 0;
  /// Largest mean error of the judged level, in either direction (m). The paper's David row:
  /// 1.56 mm; 5 mm is a fit that is visibly off somewhere.
  double max_mean_error_m = 0.005;
  /// Largest RMS error, in either direction (m): large errors over small areas.
  double max_rms_error_m = 0.015;
  /// Largest share of the scan's area outside every normal volume (dropped by the map).
  double max_unmapped_area_fraction = 0.05;
  /// End the job right after the fit when the fit itself is poor (fit.h: its mean
  /// vertex-to-scan distance): the job fails with FAILED_PRECONDITION and the report so far,
  /// instead of mapping, reconstructing and exporting an avatar that misses the scan. Off by
  /// default, so that a poor fit still delivers everything for inspection.
  bool stop_after_poor_fit = false;

  Status validate() const;
};

struct FitVerdict {
  bool poor_fit = false;
  /// Every check that failed, "; "-separated, with the measured value and the threshold.
  std::string reason;
  int level = -1;  ///< the level judged (-1: no level was evaluated)
};

/// Judges a run. `level` may be null (the run stopped before evaluating: only the fit's own
/// verdict and the map's unmapped share are judged); `map` may be null (a point cloud).
FitVerdict judge_fit(const VerdictSettings& settings, const FitReport& fit, const MapReport* map,
                     const MetricReport* level, int level_index);

}  // namespace scanrig
