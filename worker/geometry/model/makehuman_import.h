#pragma once
// The `makehuman` template: imported from the CC0 MakeHuman files (TEMPLATE_FORMAT.md), read where
// they are (never copied into the repository). Files, in `directory`:
//   base.obj            the hm08 base mesh (decimetres), incl. the joint-* helper cubes
//   PROXY.obj/.proxy    the low-poly proxy (default proxy741) and its binding to base.obj
//   default.mhskel      163 bones; joint positions = means of listed base.obj vertices
//   default_weights.mhw linear-blend weights of the 163 bones over base.obj vertices
//
// Steps: proxy positions from the binding (barycentric base vertices + offset scaled by the
// x/y/z_scale reference pairs), quads split along the shorter diagonal, coincident vertices
// welded, the eye and mouth holes closed with a fan around each hole's centroid (closed,
// manifold, genus 0); the 17 joint centres from the bones' head joints (mapping in
// makehuman_import.cpp), every MakeHuman bone's weights merged into its segment, composed
// through the binding, 4 largest kept and renormalised; decimetres -> metres with the feet on
// y = 0; DOF axes and bounds and +-30 % length bounds; sites and every landmark of the
// vocabulary (facial points: see TEMPLATE_FORMAT.md, "makehuman"); then the pelt UV.
#include <string>

#include "core/status.h"
#include "mesh/pelt_uv.h"
#include "model/template.h"

namespace scanrig {

struct MakeHumanImportSettings {
  /// Proxy mesh to use as the control mesh ("proxy741": 741 vertices; "male1591" has two
  /// components and is refused by the genus-0 check).
  std::string proxy = "proxy741";
  /// Control-mesh density: longest edges of the proxy are split until it has this many
  /// vertices (the paper's generic model has about 1000; the mannequin 1350). 0 or fewer than
  /// the proxy's own (744 for proxy741) keeps the proxy as it is.
  int control_vertices = 1200;
  /// Caps on the input files (bytes) so a wrong path cannot exhaust memory.
  int64_t max_file_bytes = 64 << 20;
  PeltSettings pelt;
  Status validate() const;
};

/// Imports the MakeHuman files in `directory` as a validated template named "makehuman".
StatusOr<Template> import_makehuman(const std::string& directory,
                                    const MakeHumanImportSettings& settings = {});

}  // namespace scanrig
