#pragma once
// Synthetic subjects with ground truth: a template in a random plausible pose, with
// random segment lengths and body shape, densified to scan resolution with surface detail, then
// degraded the way a body scanner degrades a capture (noise, holes, outliers). Everything the
// pipeline should recover is known exactly: the pose, the lengths, the clean surface and the
// landmarks.
//
// Steps (all seeded; the same seed and settings give bit-identical output):
//   1. pose: every DOF uniform in [f * lower, f * upper] of its bounds (f = pose_fraction), with
//      the hip adduction and the shoulder adduction kept one-sided so limbs stay apart; root yaw
//      within max_root_yaw_deg, a small root translation. Lengths: rest * (1 + U(-v, v)).
//   2. body shape in the rest pose: a smooth displacement along the normal, sum of per-bone
//      girth offsets (blended by the skin weights) and a few low-frequency waves.
//   3. densify: edge splits on the control mesh, then Loop subdivision, to the target triangle
//      count (within a few triangles of it).
//   4. pose by linear blend skinning (Eq. 1), then surface detail along the posed normals: folds
//      (1-10 mm, band-limited waves under a low-frequency envelope) and finer texture, fixed to
//      the body (a function of the rest-pose position). This is the clean truth surface.
//   5. the scan: Gaussian noise along the normal, holes (patches removed under the arms, on the
//      soles, on the top of the head and elsewhere), outliers (small floating triangles).
//   6. landmarks: joints by forward kinematics, sites by their bones, surface landmarks at their
//      (face, barycentric) definition carried exactly through densification onto the clean
//      surface; optionally a noisy copy.
#include <array>
#include <cstdint>
#include <string>

#include "core/status.h"
#include "mesh/regions.h"
#include "mesh/triangle_mesh.h"
#include "model/landmarks.h"
#include "model/skeleton.h"
#include "model/template.h"
#include "synth/garment.h"

namespace scanrig {

struct SynthSettings {
  /// Seed of every random choice.
  uint64_t seed = 1;
  /// Triangles of the clean surface, 10^4 .. 10^6 (the scan has fewer after holes).
  int64_t target_triangles = 250'000;
  /// Each DOF is drawn within this fraction of its bounds (0 = rest pose, 1 = anywhere within
  /// the bounds, which includes implausible and self-intersecting combinations).
  double pose_fraction = 0.35;
  /// Root rotation about the vertical axis, uniform in +-this (degrees).
  double max_root_yaw_deg = 30.0;
  /// Root translation, uniform in +-this on x and z (m).
  double max_root_translation_m = 0.2;
  /// Segment lengths: rest * (1 + U(-v, v)), clamped to the skeleton's bounds.
  double length_variation = 0.15;
  /// Body shape: amplitude of the smooth girth and low-frequency variation (mm).
  double shape_amplitude_mm = 12.0;
  /// Surface detail: amplitude of the folds (mm); the finer texture is 15 % of it.
  double detail_amplitude_mm = 5.0;
  /// Scanner noise: standard deviation along the normal (mm); 0 = none.
  double noise_mm = 0.0;
  /// Fraction of the surface area removed as holes, [0, 0.5].
  double hole_fraction = 0.0;
  /// Outliers: floating triangles with this fraction of the scan's vertex count, [0, 0.5].
  double outlier_fraction = 0.0;
  /// Noisy landmarks: isotropic Gaussian of this standard deviation (mm); 0 = no noisy copy.
  double landmark_noise_mm = 0.0;
  /// A loose garment over the posed body (synth/garment.h); its surface replaces the body's
  /// where it hides it. kNone keeps the plain body, byte for byte as without this option.
  GarmentKind garment = GarmentKind::kNone;
  /// A hand-held prop (synth/garment.h).
  PropKind prop = PropKind::kNone;

  Status validate() const;
};

struct SynthReport {
  int subdivision_levels = 0;
  int control_edge_splits = 0;
  int64_t clean_triangles = 0;
  int64_t scan_triangles = 0;
  int64_t scan_vertices = 0;
  double hole_area_fraction = 0;  ///< removed area / clean area
  int64_t outlier_triangles = 0;
  /// Clean-surface triangles and area by region (body, garment, prop; mesh/regions.h): the
  /// body's after the faces the garment hides or the prop contains are removed.
  std::array<int64_t, kSurfaceRegionCount> region_triangles{};
  std::array<double, kSurfaceRegionCount> region_area_m2{};
  int64_t hidden_body_triangles = 0;
  double seconds = 0;
};

struct Subject {
  std::string template_name;
  SynthSettings settings;
  Pose pose;  ///< the true pose and lengths
  /// Posed, shaped, with detail, before noise, holes, outliers. A dressed subject's carries the
  /// per-vertex scalar "region" (mesh/regions.h): body 0, garment 1, prop 2; so does its scan.
  TriangleMesh clean;
  TriangleMesh scan;            ///< what a scanner would deliver
  LandmarkSet landmarks;        ///< exact (points only)
  LandmarkSet noisy_landmarks;  ///< empty unless settings.landmark_noise_mm > 0
  SynthReport report;
};

/// Makes a subject from `tmpl` (any valid template with skin weights and landmark
/// definitions). Errors: invalid settings, a template without skin or faces.
StatusOr<Subject> make_subject(const Template& tmpl, const SynthSettings& settings);

/// The ground truth as JSON: template, seed, settings, root translation, every DOF by name
/// (rad), every length group by name (m), counts; for a dressed subject also "regions": the
/// garment and prop, the label of each region and its clean triangles and area.
std::string truth_to_json(const Subject& subject, const Skeleton& skeleton);

/// Writes DIR/scan.drc, scan.ply, landmarks.json (+ landmarks_noisy.json), truth.json and
/// truth_clean.ply, creating DIR.
Status write_subject(const Subject& subject, const Skeleton& skeleton,
                     const std::string& directory);

}  // namespace scanrig
