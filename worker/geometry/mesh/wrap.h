#pragma once
// A closed surface wrapped around a scan at control resolution (docs/pipeline.md, "The wrap"):
// the morphological closing of the scan's solid by a ball, as a shrink-wrap would leave it.
// Cloth that joins the legs or hangs from an arm to the torso is one solid with the body under
// it; a control surface made of limbs leaves surface inside that solid, with no scan to map to,
// where the wrap lies on the cloth.
//
// On a grid of spacing h over the scan's box:
//   1. every node gets its distance to the scan (exact within 1.5 h, through a distance
//      transform beyond);
//   2. the outside is flood-filled from the box's border through nodes farther than r from
//      the surface (r = closing_radius_m), so it cannot leak through a gap narrower than 2 r
//      nor through a hole of the scan smaller than that;
//   3. the wrap is where the distance to the outside is r: on the scan where the solid is
//      convex at scale r, bridging narrower gaps and concavities;
//   4. polygonised (mesh/polygonise.h) and remeshed isotropically (mesh/isotropic_remesh.h) to
//      about target_vertices, every vertex on the trilinear interpolant of that distance.
// The result may have handles (an arm on the hip leaves a loop wider than 2 r): the report
// gives its genus.
#include <array>

#include "core/status.h"
#include "mesh/triangle_mesh.h"

namespace scanrig {

struct WrapSettings {
  double voxel_m = 0.008;          ///< grid spacing h
  double closing_radius_m = 0.03;  ///< r: gaps narrower than 2 r are bridged
  /// The wrap lies this far outside the closing. At zero, the closing of a sheet thinner than
  /// a spacing (a fold's edge, a finger) is a lace of handles; a spacing of lift keeps every
  /// part a solid at least twice that thick (Zenobia: genus 408 at 0, 0 at 8 mm).
  double lift_m = 0.008;
  int target_vertices = 1600;        ///< of the remeshed wrap
  int64_t max_grid_nodes = 8000000;  ///< the spacing grows for a box that needs more
  Status validate() const;
};

struct WrapReport {
  std::array<int, 3> grid{0, 0, 0};
  double voxel_m = 0;  ///< the spacing used
  int64_t outside_nodes = 0;
  int genus = -1;
  double seconds = 0;
};

/// Errors: InvalidArgument for bad settings or a scan without faces; FailedPrecondition when
/// the closing leaves no surface (a scan that encloses no volume, such as a lone sheet).
StatusOr<TriangleMesh> wrap_scan(const TriangleMesh& scan, const WrapSettings& settings,
                                 WrapReport* report = nullptr);

}  // namespace scanrig
