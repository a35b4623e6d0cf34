#pragma once
// Vector displacement: three channels per texel, the offset from the control surface to the scan
// in the control triangle's own frame (tangent, bitangent, normal), beside the scalar map of the
// paper (docs/pipeline.md, "map", "Vector displacement").
//
// Why: the scalar map moves each control point only along its interpolated normal, so scan
// surface that overhangs the control mesh (a fold of cloth lying over itself, the inside of a
// cloak between an arm and the torso) cannot be reached: where the normal meets no scan surface
// the reconstruction keeps the control's own surface, inside the subject's solid, or one layer
// of a fold. A texel of the vector map may also move sideways. It is baked from the scalar map:
// where the scalar point pc + d nc lies farther than `snap_from_m` from the scan, the texel
// holds the offset to the scan's closest point to it instead; elsewhere it holds (0, 0, d), the
// scalar map's own point, exactly. The scalar map stays the default output; the pipeline
// bakes this one on request, evaluates the levels it gives and writes displacement_vector.exr.
//
//   VectorDisplacementReport report;
//   SCANRIG_ASSIGN_OR_RETURN(VectorDisplacementImage v,
//       bake_vector_displacement(control, scalar, closest_on_scan, {}, &report));
//   SCANRIG_ASSIGN_OR_RETURN(ReconstructedMesh l3, reconstruct_level_vector(control, v, 3));
#include <cstdint>
#include <functional>
#include <vector>

#include "core/status.h"
#include "core/vec.h"
#include "map/displacement_image.h"
#include "mesh/triangle_mesh.h"

namespace scanrig {

struct VectorDisplacementImage {
  int width = 0, height = 0;
  /// Row-major, 3 floats per texel (metres): along the frame's tangent t and bitangent b, and d
  /// along the interpolated normal nc exactly as the scalar map's d (so that a texel that does
  /// not move sideways reproduces the scalar map's point: pc + x t + y b + d nc). Same texel
  /// convention as DisplacementImage.
  std::vector<float> tbn_m;

  bool empty() const { return width <= 0 || height <= 0; }
};

/// Bilinear sample of the three channels at chart position uv (clamped to the image).
Vec3 sample_bilinear(const VectorDisplacementImage& image, Vec2 uv);

/// The orthonormal frame of a control point: n the unit interpolated normal (Eq. 20
/// normalised), t the face's chart direction of increasing u made orthogonal to n, b = n x t.
/// The bake and the reconstruction use the same frame at the same (face, a, b), so they are
/// exact inverses of each other.
struct ControlFrame {
  Vec3 t, b, n;
};
ControlFrame control_frame(const TriangleMesh& control, const std::vector<Vec3>& normals,
                           int32_t face, double a, double b);

/// The closest point of the scan to `query` within `max_distance_m`; false when there is none.
using ClosestScanPoint = std::function<bool(Vec3 query, double max_distance_m, Vec3* closest)>;

struct VectorDisplacementSettings {
  /// Bake the vector map and evaluate its levels beside the scalar map's (pipeline setting
  /// "vector_displacement": {"enabled": true}).
  bool enabled = false;
  /// A texel moves sideways only where the scalar map's point is farther than this from the
  /// scan: below it the scalar map already holds the surface.
  double snap_from_m = 0.001;
  /// The farthest a texel's point may move from the scalar map's point to reach the scan.
  double max_move_m = 0.05;
  /// Worker threads; 0 = all hardware threads.
  int threads = 0;

  Status validate() const;
};

struct VectorDisplacementReport {
  int64_t chart_texels = 0;    ///< texel centres inside the control's UV triangles
  int64_t snapped_texels = 0;  ///< of those, moved onto the scan beside the normal
  /// Of the texels farther than snap_from_m from the scan, those with no scan point within
  /// max_move_m (left as the scalar map has them).
  int64_t unreached_texels = 0;
  double mean_move_m = 0;  ///< mean distance moved by the snapped texels
  double seconds = 0;
};

/// Bakes the vector map at the scalar map's resolution (see the top of this file). Texels
/// outside every UV triangle take the scalar map's (filled) value along the normal.
StatusOr<VectorDisplacementImage> bake_vector_displacement(
    const TriangleMesh& control, const DisplacementImage& scalar,
    const ClosestScanPoint& closest_on_scan, const VectorDisplacementSettings& settings = {},
    VectorDisplacementReport* report = nullptr);

}  // namespace scanrig
