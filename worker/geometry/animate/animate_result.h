#pragma once
// `scanrig animate RESULT_DIR --bvh FILE --level L --out DIR` as library functions (paper
// 6.2): load what a pipeline run left in its output folder, drive it with a BVH clip,
// and write one reconstructed detail mesh per frame, the rigged .glb with the clip, and a few
// rendered frames.
#include <string>
#include <vector>

#include "animate/bvh.h"
#include "animate/foot_contact.h"
#include "animate/loop_clip.h"
#include "animate/retarget.h"
#include "core/status.h"
#include "map/displacement_image.h"
#include "mesh/triangle_mesh.h"
#include "model/skeleton.h"

namespace scanrig {

struct Template;

/// A fitted result ready to animate: the control mesh in the skeleton's rest pose (with skin
/// and the pelt chart), the skeleton, the subject's segment lengths and the detail layer.
struct AnimatableResult {
  std::string template_name;
  TriangleMesh rest_control;
  Skeleton skeleton;
  std::vector<double> lengths_m;  ///< the fitted pose's lengths (Pose::lengths_m order)
  DisplacementImage displacement;
  /// The residual layer (map/residual_layer.h) in the rest pose with its own skin, when one was
  /// given: the scan surface no normal volume holds, exported beside the control mesh.
  TriangleMesh rest_layer;
  /// Largest distance between the stored fitted mesh and the rest control re-posed by the
  /// fitted pose (inverse-skinning round trip), m.
  double unpose_residual_m = 0;
};

/// The one place a fitted control mesh is unposed (used by `scanrig run`'s export stage on the
/// meshes in memory and by load_animatable_result on a result folder): `fitted` has the
/// template's topology and is posed by `fitted_pose` (the registered pose, section 3); every
/// vertex is brought back to the skeleton's rest pose by inverting its linear blend skinning
/// (Eq. 1, the template's weights: the fit keeps the template's topology). The rest control
/// takes the template's skin, UV chart and faces, and fresh vertex normals; `displacement` is
/// carried over as is. `layer`, if given (a residual layer, skinned, in the same pose), is
/// unposed by its own skin into rest_layer. Errors: FailedPrecondition for a template (or a
/// layer) without skin, a mesh of other topology or a singular blended bone transform;
/// InvalidArgument for a pose out of bounds.
StatusOr<AnimatableResult> make_animatable_result(const Template& tmpl, const TriangleMesh& fitted,
                                                  const Pose& fitted_pose,
                                                  DisplacementImage displacement,
                                                  const TriangleMesh* layer = nullptr);

/// Reads a pipeline output folder (pipeline/run.h): report.json (input.template and the
/// registered pose), fitted.obj (the fitted control mesh, in the registered pose) and
/// displacement.png, and unposes the fitted mesh with make_animatable_result.
/// Errors: NotFound for a missing file; FailedPrecondition for a result whose template has no
/// skin or whose fitted mesh does not have the template's topology.
StatusOr<AnimatableResult> load_animatable_result(const std::string& result_dir,
                                                  const std::string& makehuman_dir = "");

struct AnimateFilesSettings {
  int level = 2;                   ///< reconstruction level of the per-frame meshes (0-6)
  RetargetSettings retarget;       ///< frame range / step; lengths come from the result
  bool write_frame_meshes = true;  ///< DIR/frame_NNNN.ply, the detail surface per frame
  bool write_glb = true;           ///< DIR/animated.glb: rigged control + displacement + clip
  int pictures = 4;                ///< rendered frames (DIR/frame_NNNN.png), evenly spaced
  int picture_size = 384;          ///< pixels (height; width is 3/4 of it)
  /// Move the root up or down per frame so the standing foot's lowest vertex is on the floor
  /// (animate/foot_contact.h); off: the retargeted height as is.
  bool plant_feet = true;
  /// Make the clip loop without a jump at the seam (animate/loop_clip.h), before the feet are
  /// planted.
  bool loop = false;
  LoopSettings loop_settings;
  /// animated.glb with a root bone on the floor carrying the root motion (export_glb.h).
  bool root_bone = false;
  /// animated.glb bound in a T-pose (animate/t_pose.h) rather than the template's A-pose.
  bool t_pose = false;

  Status validate() const;
};

struct AnimateFilesReport {
  RetargetReport retarget;
  FootContactReport foot_contact;  ///< zeros without plant_feet
  LoopReport loop;                 ///< zeros without loop
  int frames = 0;
  int64_t detail_vertices = 0;
  std::vector<std::string> files;  ///< written, relative to the output folder
  double seconds = 0;
};

/// Retargets `clip` onto `result`, reconstructs the detail per frame following the posed
/// control mesh's continuous normal, and writes the files into `out_dir` (created).
StatusOr<AnimateFilesReport> animate_to_files(const AnimatableResult& result, const BvhClip& clip,
                                              const std::string& out_dir,
                                              const AnimateFilesSettings& settings = {});

}  // namespace scanrig
