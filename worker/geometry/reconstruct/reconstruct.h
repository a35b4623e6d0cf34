#pragma once
// Reconstruction from the control mesh and the displacement image (paper section 5 end and
// section 6.3; docs/pipeline.md, "reconstruct"): the control mesh is subdivided and every vertex is
// placed at pc + d(u) nc, with pc and nc interpolated over the CONTROL triangle (Eq. 20), u its
// chart position (Eq. 21) and d sampled bilinearly from the image.
//
//   SCANRIG_ASSIGN_OR_RETURN(ReconstructedMesh l3, reconstruct_level(control, image, 3));
//   SCANRIG_ASSIGN_OR_RETURN(ReconstructedMesh ad, reconstruct_adaptive(control, image, {}));
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/status.h"
#include "map/control_surface.h"
#include "map/displacement_image.h"
#include "map/vector_displacement.h"
#include "mesh/triangle_mesh.h"

namespace scanrig {

struct ReconstructedMesh {
  /// positions, faces (same orientation as the control), a chart (uvs + uv_faces) and
  /// scalars["displacement_m"].
  TriangleMesh mesh;
  /// Where each vertex sits over the control surface: (face, a, b, d). Re-evaluating
  /// normal_volume_point() on a posed control mesh animates the detail (section 6.2).
  std::vector<NormalVolumeCoordinates> binding;
};

/// A point of the control surface handed to a displacement function.
struct ControlSample {
  int32_t face = -1;
  double a = 0, b = 0;
  Vec2 uv;
  Vec3 pc, nc;
};
using DisplacementFunction = std::function<double(const ControlSample&)>;

/// Maximum uniform level: level 6 would already be ~4000 x the control's face count.
inline constexpr int kMaxUniformLevel = 6;

/// Uniform 1-to-4 subdivision applied `level` times (0 = the control mesh itself), every vertex
/// displaced by `displacement`. A vertex shared by faces that place it differently in the chart
/// (a seam) gets the mean of its displacements, so the mesh stays watertight. Vertex counts:
/// V + E (n - 1) + F (n - 1)(n - 2) / 2 with n = 2^level (the control's vertices first).
StatusOr<ReconstructedMesh> subdivide_displaced(const TriangleMesh& control, int level,
                                                const DisplacementFunction& displacement);

/// subdivide_displaced with d sampled bilinearly from `image` at each vertex's chart position.
StatusOr<ReconstructedMesh> reconstruct_level(const TriangleMesh& control,
                                              const DisplacementImage& image, int level);

/// subdivide_displaced's grid with every vertex placed at pc + the vector map's offset in the
/// control frame (map/vector_displacement.h). The binding keeps only the offset's part along nc:
/// animating these levels through it would drop the sideways part, so the pipeline evaluates
/// them and does not animate or export them.
StatusOr<ReconstructedMesh> reconstruct_level_vector(const TriangleMesh& control,
                                                     const VectorDisplacementImage& image,
                                                     int level);

struct AdaptiveSettings {
  /// Refine a triangle while the displaced surface deviates from it by more than this at its
  /// edge midpoints or centroid. Smaller: more triangles where the displacement varies.
  double target_error_m = 2e-4;
  /// Stop refining when the mesh reaches this many triangles (closure may add a few more).
  int64_t max_triangles = 300'000;
  /// Bisections below one control triangle at most (2 bisections ~ one uniform level).
  int max_depth = 12;

  Status validate() const;
};

struct AdaptiveReport {
  int64_t triangles = 0;
  int64_t vertices = 0;
  int64_t bisections = 0;
  double max_remaining_error_m = 0;  ///< largest estimate among the final triangles
  /// Final triangles still above target because they reached max_depth (image noise, or
  /// detail finer than the texels, can keep a few from ever getting within target).
  int64_t triangles_at_max_depth = 0;
  /// "target_error" (every triangle within target), "max_triangles" or "max_depth".
  std::string termination;
  double seconds = 0;
};

/// Adaptive subdivision: newest-vertex bisection starting from each control triangle's longest
/// edge, always bisecting a triangle together with its neighbour across the refinement edge
/// (conforming closure), so the mesh has no T-junctions (no cracks). Refines the triangle with
/// the largest error first until every triangle is within target_error_m or the budget is hit.
StatusOr<ReconstructedMesh> reconstruct_adaptive(const TriangleMesh& control,
                                                 const DisplacementImage& image,
                                                 const AdaptiveSettings& settings = {},
                                                 AdaptiveReport* report = nullptr);

}  // namespace scanrig
