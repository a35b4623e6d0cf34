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
// export_draco_levels_glb writes the rig with detail levels as Draco-compressed skinned meshes.
#include <string>
#include <vector>

#include "core/status.h"
#include "map/control_surface.h"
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

inline constexpr const char* kDracoExtension = "KHR_draco_mesh_compression";

/// A mesh for export_draco_levels_glb: rest pose, with skin (e.g. level_skin) and optionally
/// vertex normals.
struct GlbLevel {
  std::string name;  ///< mesh and node name, e.g. "level_3"
  const TriangleMesh* mesh = nullptr;
};

struct DracoLevelSettings {
  /// Position quantisation: 2^-bits of the bounding box's largest side, 14 bits = 0.11 mm on a
  /// 1.8 m subject (below the paper's level-4 errors); fewer bits, smaller files.
  int position_bits = 14;
  /// Normal quantisation (octahedral); 10 bits shade without visible banding.
  int normal_bits = 10;
  /// Draco's encoder speed, 0 (smallest) to 10 (fastest): 8 encodes levels 1-3 of the mannequin
  /// in ~0.1 s; 5 makes the file ~25 % smaller in twice the time.
  int speed = 8;

  Status validate() const;
};

/// The rigged control mesh as export_rigged_glb writes it (no displacement, no animation), plus
/// every mesh of `levels` as a further mesh node skinned to the same joints, its primitive
/// compressed with Draco (KHR_draco_mesh_compression: POSITION, NORMAL if present, JOINTS_0,
/// WEIGHTS_0 and the indices). The level primitives have no uncompressed fallback, so the
/// extension is listed as required: a loader without a Draco decoder refuses the file, which is
/// why it is a file of its own beside the plain avatar glb. Errors: as export_rigged_glb; a
/// level without faces, without skin, or with bone indices outside the skeleton.
Status export_draco_levels_glb(const TriangleMesh& control, const Skeleton& skeleton,
                               const std::vector<GlbLevel>& levels, const std::string& path,
                               const GlbExportSettings& settings = {},
                               const DracoLevelSettings& draco = {});

/// Skin weights of a mesh bound to `control` (a reconstructed level's binding: face and
/// barycentrics of corners 0 and 1): the corners' weights blended with the barycentrics, the
/// four largest kept and renormalised. Errors: a binding outside `control`, a control without
/// skin.
StatusOr<std::vector<SkinInfluences>> level_skin(
    const TriangleMesh& control, const std::vector<NormalVolumeCoordinates>& binding);

}  // namespace scanrig
