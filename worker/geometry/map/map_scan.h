#pragma once
// The map stage (paper section 5, Fig. 9; docs/pipeline.md, "map"): every scan vertex is mapped
// into the control mesh's normal volume (map/normal_volume.h), the scan's triangles are rasterised
// in the control's UV chart interpolating d, uncovered texels are filled (push-pull), and the
// image's 16-bit quantisation is recorded.
//
//   SCANRIG_ASSIGN_OR_RETURN(MapResult r, map_scan(fitted_control, scan, MapSettings{}, {}));
//   write_displacement_image("map.png", r.image);   // map/image_io.h
#include <cstdint>
#include <string>
#include <vector>

#include "core/progress.h"
#include "core/status.h"
#include "map/control_surface.h"
#include "map/displacement_image.h"
#include "mesh/triangle_mesh.h"

namespace scanrig {

struct MapSettings {
  /// Image width and height in texels. 2048 keeps texels below ~1 mm on a full-body chart;
  /// memory and time grow with the square (2048: 16 MiB of floats, ~0.3 s).
  int resolution = 2048;
  /// Half-thickness of the normal volume: scan points farther than this from the control
  /// surface (along the interpolated normal) are left unmapped. Larger values tolerate a
  /// looser fit but let thin parts (arm against torso) see each other's volumes.
  double max_distance_m = 0.05;
  /// Two solutions for one point whose displacements differ by more than this are a fold
  /// (non-injective mapping); closer ones are the same point seen from adjacent faces.
  double fold_tolerance_m = 1e-4;
  /// Fill texels no scan triangle covers (push-pull) so reconstruction never reads garbage.
  bool fill_holes = true;
  /// Worker threads for the per-vertex mapping; 0 = all hardware threads.
  int threads = 0;

  Status validate() const;
};

struct MapReport {
  int64_t scan_vertices = 0;
  int64_t mapped_vertices = 0;
  int64_t unmapped_vertices = 0;  ///< in no normal volume within max_distance_m
  int64_t folded_vertices = 0;    ///< in several (distinct d): non-injective regions
  /// Share of the scan's area outside every normal volume: what the displacement map cannot
  /// hold (each triangle counts with the share of its corners that are unmapped).
  double unmapped_area_fraction = 0;
  double folded_area_fraction = 0;  ///< likewise for folded corners
  int64_t scan_triangles = 0;
  int64_t rasterised_triangles = 0;
  int64_t seam_split_triangles = 0;  ///< straddling a UV seam: rasterised once per side
  int64_t skipped_triangles = 0;     ///< with an unmapped vertex
  int64_t chart_texels = 0;          ///< texel centres inside the control's UV triangles
  int64_t covered_chart_texels = 0;  ///< of those, written by a scan triangle
  double covered_fraction = 0;       ///< covered_chart_texels / chart_texels
  double d_min_m = 0, d_max_m = 0;   ///< range of the mapped vertices' displacements
  double mean_abs_d_m = 0;
  double quantisation_scale_m = 0;  ///< one 16-bit step
  double quantisation_error_m = 0;  ///< e = half a step
  double seconds_index = 0, seconds_mapping = 0, seconds_raster = 0, seconds_fill = 0;
  double seconds_total = 0;
};

struct MapResult {
  DisplacementImage image;  ///< float values; offset/scale/e of its 16-bit form set
  MapReport report;
  /// (face, a, b, d) of every scan vertex (face -1: unmapped).
  std::vector<NormalVolumeCoordinates> scan_coordinates;
  /// 1 where a scan triangle wrote the texel, 0 where it was filled (row-major).
  std::vector<uint8_t> covered;
};

/// Maps `scan` (a triangle mesh) over `control` (which needs a UV chart; its normals, if one
/// per vertex, define the normal volume, else area-weighted ones are used). Fails on invalid
/// input or settings, or Cancelled.
StatusOr<MapResult> map_scan(const TriangleMesh& control, const TriangleMesh& scan,
                             const MapSettings& settings = {},
                             const StageControl& control_flow = {});

/// One line: mapped / unmapped / folded counts, coverage, range and e.
std::string format_map_report(const MapReport& report);

}  // namespace scanrig
