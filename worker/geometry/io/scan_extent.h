#pragma once
// The scan's extent, checked before any stage sizes its work by it (docs/pipeline.md, "decode").
//
// A file can decode and still be hostile or broken: a few flipped bytes in a Draco stream throw
// some vertices hundreds of metres away, or join far-apart vertices into huge triangles. Every
// later stage then pays for the bounding box, not for the subject: a bounding-volume hierarchy
// over triangles that span the whole box answers each closest-point query by visiting most of
// them, and a 20k-triangle scan that takes seconds ran for minutes. So, from the scan alone:
//
//   centre  c = the per-axis median of the vertices         (robust to any 49 % of outliers)
//   radius  r = the radius_quantile of |p - c|               (a standing person: ~0.75 m)
//   a far outlier is a vertex with |p - c| > far_outlier_factor * r,
//   a spurious triangle has an edge longer than max_edge_factor * r.
// Far outliers and the triangles that use them, and spurious triangles, are cut (and reported);
// a scan where they are more than max_cut_fraction of the vertices or triangles, or that still
// spans more than max_extent_m, is refused: it is not one subject.
//
//   SCANRIG_ASSIGN_OR_RETURN(ScanExtentReport cut, bound_scan_extent(scan, settings.extent));
#include <cstdint>

#include "core/status.h"
#include "io/scan.h"

namespace scanrig {

/// JSON section "extent".
struct ScanExtentSettings {
  /// Quantile of the vertices' distances from the median centre taken as the subject's radius
  /// (a standing person: ~0.75 m). Up to 1 - radius_quantile of the vertices may be outliers
  /// without inflating it.
  double radius_quantile = 0.9;
  /// A vertex farther than this many radii from the centre is a far outlier. 3.5 radii reach
  /// a staff held at arm's length overhead; the outliers a broken file makes are metres away.
  double far_outlier_factor = 3.5;
  /// A triangle with an edge longer than this many radii (0.6: ~45 cm on a person; a scan's
  /// triangles are millimetres to a few centimetres) joins parts that are not neighbours.
  double max_edge_factor = 0.6;
  /// Refuse the scan when the cut would remove more than this share of its vertices or of its
  /// triangles: a cut that large is not cleaning, the file is not of one subject.
  double max_cut_fraction = 0.01;
  /// Refuse a scan whose bounding-box diagonal still exceeds this after the cut (metres): a
  /// person with a prop fits in 5 m; a scan in millimetres read as metres does not.
  double max_extent_m = 5.0;

  Status validate() const;
};

struct ScanExtentReport {
  double robust_radius_m = 0;
  double extent_m = 0;               ///< bounding-box diagonal after the cut
  int64_t far_outlier_vertices = 0;  ///< removed (with every triangle that uses one)
  int64_t spurious_triangles = 0;    ///< removed for an over-long edge (not counting the above)
  int64_t removed_triangles = 0;     ///< all triangles removed
  int64_t removed_vertices = 0;      ///< far outliers plus vertices no kept triangle uses
  bool cut() const { return removed_vertices > 0 || removed_triangles > 0; }
};

/// Cuts far outliers and spurious triangles from `scan` in place (every per-vertex attribute
/// follows its vertex), or refuses it (InvalidArgument naming the measurement) as above.
StatusOr<ScanExtentReport> bound_scan_extent(Scan& scan, const ScanExtentSettings& settings = {});

}  // namespace scanrig
