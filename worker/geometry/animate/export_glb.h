#pragma once
// The product's rigged export (issue 6): a glTF 2.0 binary a web portal or game engine loads.
//
// Built on the template writer (model/template_io.h write_rigged_glb: mesh with positions,
// normals, TEXCOORD_0 = the pelt UV, JOINTS_0/WEIGHTS_0, 17 joint nodes, inverse bind matrices)
// and adds:
//  - the displacement image, embedded as a 16-bit PNG in the binary chunk, and referenced from
//    the mesh's material through our extension SCANRIG_displacement (see
//    animate/SCANRIG_displacement.md). It is listed in extensionsUsed, not extensionsRequired,
//    so a loader that ignores it still gets a valid, animatable mesh;
//  - optionally a motion clip as a glTF animation: one rotation sampler per joint node (the
//    joint's rotation relative to the rest pose) and a translation sampler on the root node.
#include <string>
#include <vector>

#include "core/status.h"
#include "map/displacement_image.h"
#include "mesh/triangle_mesh.h"
#include "model/skeleton.h"

namespace scanrig {

inline constexpr const char* kDisplacementExtension = "SCANRIG_displacement";

/// A clip in skeleton poses (e.g. retarget()'s output), sampled every frame_time_s.
struct GlbAnimation {
  std::string name = "motion";
  double frame_time_s = 1.0 / 30;
  std::vector<Pose> poses;
};

struct GlbExportSettings {
  std::string generator = "scanrig";
  std::string mesh_name = "control_mesh";
  /// If set, this file is embedded as the displacement image instead of encoding the image
  /// anew (which costs ~0.3 s for a 2048^2 map): it must be write_displacement_image's 16-bit
  /// PNG of the same image, as the pipeline's map stage leaves it (displacement.png).
  std::string displacement_png_path;
};

/// Writes `control` (rest pose, with skin and UVs) rigged to `skeleton`, with the displacement
/// image if given and the animation if given. Errors: what write_rigged_glb reports (no skin,
/// no UVs, bad weights), an empty image, poses with the wrong DOF count or non-finite values,
/// a non-positive frame time, files that cannot be written.
Status export_rigged_glb(const TriangleMesh& control, const Skeleton& skeleton,
                         const DisplacementImage* displacement, const GlbAnimation* animation,
                         const std::string& path, const GlbExportSettings& settings = {});

}  // namespace scanrig
