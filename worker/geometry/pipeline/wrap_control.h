#pragma once
// The wrap as a control model (docs/pipeline.md, "The wrap"): the scan's closing
// (mesh/wrap.h) rigged from the fitted body, so cloth that makes one solid with the body (a
// robe joining the legs, a cloak over an arm) has a control surface on it rather than limbs
// inside it with no scan to map to.
//
//   SCANRIG_ASSIGN_OR_RETURN(WrapControl w, wrap_control(body_tmpl, pose, fitted_body.mesh,
//                                                        scan, settings.garment));
//   // w.tmpl is a Template (rest pose, skin, pelt chart, landmarks); w.posed is the wrap in
//   // the scan's pose with the same chart: the pipeline maps the scan onto it.
//
// Skin: every wrap vertex takes the influences of its closest point on the fitted body
// (blended over that triangle's corners), then the influences are averaged over the wrap's
// edges a few times so cloth spanning two limbs blends between them rather than tearing
// where the closest limb changes. Rest pose: the posed wrap unposed by that skin (inverse
// linear blend skinning, as every fitted control mesh is). Chart: the humanoid pelt seams
// (model/template.h) on the rest wrap, which must be genus 0. Landmarks: the body's joint and
// site landmarks as they are, its surface landmarks moved to the closest wrap point at rest.
#include <string>

#include "core/status.h"
#include "mesh/triangle_mesh.h"
#include "model/skeleton.h"
#include "model/template.h"
#include "pipeline/garment_choice.h"

namespace scanrig {

struct WrapControl {
  Template tmpl;       ///< named "<body>_wrap"
  TriangleMesh posed;  ///< the wrap in the scan's pose, with tmpl's chart and skin
  int genus = -1;
  double wrap_seconds = 0;
  double rig_seconds = 0;
  double unpose_residual_m = 0;  ///< re-posing the rest wrap against the posed one
};

/// Errors: FailedPrecondition when the wrap has handles (genus > 0: the pelt chart needs a
/// sphere) or cannot be unposed or charted; what wrap_scan reports.
StatusOr<WrapControl> wrap_control(const Template& body, const Pose& pose,
                                   const TriangleMesh& fitted_body, const TriangleMesh& scan,
                                   const GarmentChoiceSettings& settings);

}  // namespace scanrig
