#pragma once
// Which control mesh a scan gets (docs/pipeline.md, "Garment variants"): the body, or a
// template variant whose surface covers a garment that joins the legs, or an arm to the torso
// (a cape, a cloak), or both. The evidence is measured
// on the scan after the body's fit and map: the scan surface outside every normal volume of the
// body (the residual layer) in patches that span both legs is cloth between the legs that no
// surface over the body can hold -- a robe, a dress, a long skirt. Its lowest reach along the
// posed legs gives the hem, which is carried to the rest pose along the same legs, so the
// variant is built for the template's proportions whatever the subject's. Patches that span
// one arm and the torso are cloth between them (a cape over the arm, a cloak wrapping a hanging
// arm): the variant gets a web on that side, reaching as far down the arm as the patches do.
//
//   const GarmentEvidence e = measure_garment_evidence(tmpl.skeleton, registered.pose,
//                                                      residual, settings.garment);
//   for (const MannequinShape& shape : garment_variant_shapes(e)) ... build, fit, map, then
//   const GarmentPick pick = pick_garment_variant(body_measures, variant_measures, s);
//
// The variant is registered with robe_landmarks(): a knee the robe covers is put on the
// straight line from its hip to its ankle, as a robe hangs. Under cloth a knee landmark marks
// the cloth over the knee (a few centimetres in front of the joint, further where the cloth
// drapes over it), and the variant's tube below the hips follows the legs' bones, so a knee
// bent by that offset tilts the cloth away from the scan (the back panel forward of a robe
// that hangs straight, its floor under the front) where the fit cannot bring it back.
#include <array>
#include <string>
#include <vector>

#include "core/status.h"
#include "map/residual_layer.h"
#include "model/landmarks.h"
#include "model/mannequin.h"
#include "model/skeleton.h"

namespace scanrig {

/// JSON section "garment".
struct GarmentChoiceSettings {
  /// Try the garment variants at all (else every scan gets the body).
  bool enabled = true;
  /// The robe variant is tried when residual patches that span both legs hold at least this
  /// share of the scan's area. A plain body leaves almost nothing there (a few tenths of a
  /// percent at the crotch of a noisy scan); cloth joining the legs leaves several percent.
  double min_leg_bridge_area_fraction = 0.02;
  /// The hem: this quantile of the bridging patches' vertices' positions along the legs (0 at
  /// the hips, 1 at the knees, 2 at the ankles, 3 at the toe tips: cloth over the feet). Below 1, a
  /// few stray vertices (a fold or a foot) do not drag the hem down.
  double hem_quantile = 0.97;
  /// The variant is kept only if its residual layer is at most this share of the body's
  /// (measured, not assumed: a scan the variant does not suit keeps the body).
  double max_residual_ratio = 0.8;
  /// ... and only if its fit's RMS vertex-to-scan distance is at most this multiple of the
  /// body's. A robe the tube does not follow (one that flares far beyond the tube's ease, or
  /// hangs straight past a leg swung forward) leaves the tube's panels and floor inside the
  /// cloth where the fit cannot bring them out: its residual layer can still be smaller, but
  /// the avatar carries surface far from the scan. Measured (RMS against the body's): 1.51 for
  /// such a synthetic robe, whose level-3 error doubled; 0.44-1.34 for the robes, skirts and
  /// statues the variant fits better.
  double max_fit_distance_ratio = 1.4;
  /// An arm web is tried on a side when residual patches that span that arm and the torso hold
  /// at least this share of the scan's area (measured as for the legs).
  double min_arm_bridge_area_fraction = 0.02;
  /// The web's reach: this quantile of the positions along the arm (0 shoulder, 1 elbow, 2
  /// wrist, 3 hand tip) of those patches' vertices that follow the arm.
  double arm_reach_quantile = 0.9;
  /// Register the variant with the knees it covers on the hip-ankle lines (robe_landmarks);
  /// else with the scan's own knee landmarks.
  bool straighten_covered_knees = true;
  /// Also try a control mesh wrapped around the scan (pipeline/wrap_control.h) when the
  /// evidence finds cloth between the legs or between an arm and the torso; it replaces the
  /// choice above when its level 2 (with its residual layer) is closer to the scan both ways.
  bool try_wrap = true;
  /// The wrap's closing radius: gaps narrower than twice it are bridged (mesh/wrap.h).
  double wrap_closing_radius_m = 0.03;
  /// The wrap's grid spacing.
  double wrap_voxel_m = 0.008;
  /// The wrap lies this far outside the closing (at least a grid spacing keeps thin cloth a
  /// solid of that thickness: at zero the closing of a fold's edge is lace of handles).
  double wrap_lift_m = 0.008;
  /// The wrap's vertex count.
  int wrap_vertices = 1600;

  Status validate() const;
};

struct GarmentEvidence {
  /// Share of the scan's area in residual patches whose vertices follow both a left-leg and a
  /// right-leg bone (hip, knee or ankle).
  double leg_bridge_area_fraction = 0;
  int leg_bridge_patches = 0;
  /// The hem's position along the posed legs (0 hips, 1 knees, 2 ankles, 3 toe tips); 0
  /// without evidence.
  double hem_leg_position = 0;
  /// The same position on the rest pose's legs: its height (rest-pose y, m; the mean of both
  /// legs), what the variant is built with.
  double hem_rest_height_m = 0;
  bool robe_indicated = false;

  /// One side's arm bridge: residual patches whose vertices follow a bone of that arm (shoulder,
  /// elbow, wrist) and a bone of the torso (humanoid_root, vl1, a sternoclavicular).
  struct ArmBridge {
    double area_fraction = 0;  ///< of the scan's area
    int patches = 0;
    /// How far along the posed arm the patches' arm-following vertices reach (0 shoulder, 1
    /// elbow, 2 wrist, 3 hand tip; the same on the rest pose's arm); 0 without evidence.
    double reach = 0;
    bool indicated = false;
  };
  std::array<ArmBridge, 2> arm_bridges;  ///< the subject's left, right

  bool any_indicated() const {
    return robe_indicated || arm_bridges[0].indicated || arm_bridges[1].indicated;
  }
  std::string reason;  ///< the measurements and the thresholds, in words
};

/// The variants the evidence asks for, to be fitted and compared: every indicated garment in
/// one (the robe's hem, each indicated side's web reach), and where that joins a robe to arm
/// webs, the robe alone and the webs alone as well (a combination is kept only if it beats its
/// parts). Empty without evidence.
std::vector<MannequinShape> garment_variant_shapes(const GarmentEvidence& evidence);

/// Measures the evidence on the body's residual layer (with its skin and vertex_patch) for the
/// skeleton posed by `pose` (registration's).
GarmentEvidence measure_garment_evidence(const Skeleton& skeleton, const Pose& pose,
                                         const ResidualLayer& residual,
                                         const GarmentChoiceSettings& settings);

/// The landmarks the robe variant is registered with: `landmarks`, where the robe covers the
/// knees (evidence.hem_leg_position > 1, below the knees) and the setting is on, with each
/// knee given as a point replaced by the point on its side's hip-ankle segment at the
/// skeleton's rest ratio |hip knee| / (|hip knee| + |knee ankle|); a knee given as a ray, or whose
/// hip or ankle is not a point, is kept. `moved` (optional) receives the names replaced.
LandmarkSet robe_landmarks(const LandmarkSet& landmarks, const Skeleton& skeleton,
                           const GarmentEvidence& evidence, const GarmentChoiceSettings& settings,
                           std::vector<std::string>* moved = nullptr);

struct GarmentChoice {
  bool use_variant = false;
  std::string reason;
};

/// Of several fitted and mapped variants: the index of the one to use, -1 for the body.
struct GarmentPick {
  int variant = -1;
  std::vector<GarmentChoice> choices;  ///< per variant, against the body
};

/// What the choice compares of one fitted and mapped control mesh.
struct ControlMeasures {
  double residual_area_fraction = 0;  ///< the residual layer's share of the scan's area
  double fit_rms_m = 0;               ///< the fit's RMS vertex-to-scan distance
};

/// After both were fitted and mapped: the variant if its residual layer is small enough
/// against the body's and its fitted surface lies on the scan about as well.
GarmentChoice choose_garment_variant(const ControlMeasures& body, const ControlMeasures& variant,
                                     const GarmentChoiceSettings& settings);

/// Among the variants choose_garment_variant keeps against the body, the one whose fitted
/// surface lies closest to the scan (smallest fit RMS: a web or tube left inside the cloth, with
/// no scan surface to map to, raises it); the body if none is kept.
GarmentPick pick_garment_variant(const ControlMeasures& body,
                                 const std::vector<ControlMeasures>& variants,
                                 const GarmentChoiceSettings& settings);

}  // namespace scanrig
