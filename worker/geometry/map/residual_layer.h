#pragma once
// The residual layer: the scan surface the displacement map cannot hold. Scan triangles with a
// corner outside every normal volume (a prop, a cloak's hem far from the body, a plinth) are
// cut out of the scan with one ring of mapped neighbours (so the patch overlaps the mapped
// surface instead of leaving a crack), reduced to a triangle budget by vertex clustering where
// they exceed it, and skinned like the nearest control vertex, so that they follow the avatar.
// The pipeline reconstructs every level with the layer beside it: nothing of the scan is lost.
//
//   SCANRIG_ASSIGN_OR_RETURN(ResidualLayer r,
//                            extract_residual_layer(scan, mapped.scan_coordinates, fitted, {}));
#include <cstdint>
#include <vector>

#include "core/status.h"
#include "map/control_surface.h"
#include "mesh/triangle_mesh.h"

namespace scanrig {

/// JSON section "residual".
struct ResidualSettings {
  /// Carry the unmapped scan surface as a residual layer (else it is dropped, as the paper's
  /// single displacement map drops it).
  bool enabled = true;
  /// Triangles of the whole layer at most; a larger cut is clustered on a grid until it fits
  /// (coarser cells: fewer triangles, a larger error on the layer, about half a cell).
  int64_t max_triangles = 100'000;

  Status validate() const;
};

/// One connected patch of the layer.
struct ResidualPatch {
  int64_t triangles = 0;
  double area_fraction = 0;  ///< of the scan's area (after reduction)
  /// The bones its vertices follow (the dominant bone of each), ascending: a patch that spans
  /// both legs, or an arm and the torso, is a garment bridging limbs that the control mesh
  /// leaves uncovered.
  std::vector<int32_t> bones;
};

struct ResidualReport {
  int64_t cut_triangles = 0;  ///< scan triangles cut out (with their overlap ring)
  int64_t triangles = 0;      ///< in the layer, after reduction
  int64_t vertices = 0;
  int64_t components = 0;              ///< patches (connected through shared vertices)
  double area_fraction = 0;            ///< the cut's share of the scan's area
  double cluster_cell_m = 0;           ///< 0: not reduced
  std::vector<ResidualPatch> patches;  ///< largest first
  double seconds = 0;
};

struct ResidualLayer {
  TriangleMesh mesh;  ///< in the scan's pose, skinned (empty when nothing is unmapped)
  /// Per vertex of `mesh`: its patch, an index into report.patches.
  std::vector<int32_t> vertex_patch;
  ResidualReport report;
};

/// `scan_coordinates`: the map's normal-volume coordinates of every scan vertex (face -1:
/// unmapped); `control`: the fitted control mesh (its skin weights, if any, skin the layer).
StatusOr<ResidualLayer> extract_residual_layer(
    const TriangleMesh& scan, const std::vector<NormalVolumeCoordinates>& scan_coordinates,
    const TriangleMesh& control, const ResidualSettings& settings = {});

}  // namespace scanrig
