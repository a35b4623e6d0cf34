#pragma once
// The product's rigged export (docs/pipeline.md, "export"): a glTF 2.0 binary a web portal or game
// engine loads.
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
//  - with the displacement image, its baked tangent-space normal map as the standard
//    normalTexture with TANGENT attributes (animate/normal_map.h), which every client shows.
// export_level_glb writes one reconstruction level with the same rig and material, plain or
// Draco-compressed.
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "animate/normal_map.h"
#include "core/status.h"
#include "map/control_surface.h"
#include "map/displacement_image.h"
#include "mesh/triangle_mesh.h"
#include "model/skeleton.h"
#include "reconstruct/reconstruct.h"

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
  /// If set, these bytes are embedded as the displacement image instead of encoding the image
  /// anew (which costs ~0.3 s for a 2048^2 map): encode_displacement_png of the same image
  /// (map/image_io.h), as the pipeline's map stage writes it to displacement.png.
  const std::vector<unsigned char>* displacement_png = nullptr;
  /// With a displacement image: also bake it into a tangent-space normal map
  /// (animate/normal_map.h), embedded as an 8-bit RGB PNG and referenced as the material's
  /// standard normalTexture, with MikkTSpace TANGENT attributes (mesh/tangents.h), so that
  /// clients that ignore the extension still show the detail.
  bool normal_map = true;
  NormalMapSettings normal_map_settings;
  /// If set, embedded as the normal map instead of baking one (every file of an avatar shares
  /// it): bake_control_normal_map of the same control mesh and displacement image.
  const BakedNormalMap* baked_normal_map = nullptr;
  /// Add a root bone for engines that take root motion from one (add_root_bone below).
  bool root_bone = false;
  /// The floor the root bone stands on (world y, m); NaN: the control mesh's lowest vertex.
  double floor_y_m = std::nan("");
  /// For a rest other than the skeleton's DOF frame (a T-pose rest, animate/t_pose.h: the mesh
  /// and the skeleton's rest positions in that pose, this its joints' global rotations from
  /// the DOF frame): the animation's joint rotations are re-expressed against it.
  const std::array<Mat3, kJointCount>* rest_rotations = nullptr;
  /// If set (rest pose, skinned, with vertex normals): the residual layer (map/residual_layer.h)
  /// as one more primitive of the skinned mesh, with its own untextured material, in avatar.glb
  /// and in every level file (uncompressed beside the Draco primitives there).
  const TriangleMesh* residual_layer = nullptr;
};

inline constexpr const char* kRootBoneName = "root";

/// The root bone (GlbExportSettings::root_bone): a joint node "root" on the floor under the
/// hips, parent of humanoid_root, appended to the skin's joints (no vertex is weighted to it,
/// so JOINTS_0 keeps its indices) and the scene's root. In an animation it carries the hips'
/// travel over the floor, (x, floor, z) of the hips in every frame, without rotation; the hips'
/// own translation then keeps only their height above the floor, and their rotations are
/// unchanged, so the posed mesh is the same with and without it.

/// Writes `control` (rest pose, with skin and UVs) rigged to `skeleton`, with the displacement
/// image (and its baked normal map, settings.normal_map) if given and the animation if given.
/// With a normal map, the NORMAL attribute is control_vertex_normals(control), the normals the
/// map is baked against. Errors: what write_rigged_glb reports (no skin,
/// no UVs, bad weights), an empty image, poses with the wrong DOF count or non-finite values,
/// a non-positive frame time, files that cannot be written.
Status export_rigged_glb(const TriangleMesh& control, const Skeleton& skeleton,
                         const DisplacementImage* displacement, const GlbAnimation* animation,
                         const std::string& path, const GlbExportSettings& settings = {});

inline constexpr const char* kDracoExtension = "KHR_draco_mesh_compression";

struct DracoLevelSettings {
  /// Position quantisation: 2^-bits of the bounding box's largest side, 14 bits = 0.11 mm on a
  /// 1.8 m subject (below the paper's level-4 errors); fewer bits, smaller files.
  int position_bits = 14;
  /// Normal quantisation (octahedral); 10 bits shade without visible banding.
  int normal_bits = 10;
  /// UV quantisation: 12 bits = 1/4096 of the chart, a quarter texel of a 1024 normal map.
  int texcoord_bits = 12;
  /// Draco's encoder speed, 0 (smallest) to 10 (fastest): 8 encodes levels 1-3 of the mannequin
  /// in ~0.1 s; 5 makes the file ~25 % smaller in twice the time.
  int speed = 8;

  Status validate() const;
};

/// Where export_level_glb writes a level: either or both may be set.
struct LevelGlbPaths {
  std::string plain;  ///< uncompressed: any glTF client loads it
  std::string draco;  ///< Draco-compressed (KHR_draco_mesh_compression, then required)
};

/// One reconstruction level (reconstruct_level's output, rest pose) as a file of its own, so a
/// client picks a level by picking a file and never draws two: the same 17-joint rig, the level
/// skinned with level_skin's weights, the pelt UVs, the material with the control's normal map
/// (settings.baked_normal_map, or baked now from `displacement`; the level's NORMAL and TANGENT
/// are the control surface's interpolated frames, which the map is baked against, so the map
/// applies unchanged), 16-bit indices where the vertices fit; in the Draco file always (a level of
/// more than 65,535 vertices becomes several primitives, cut by faces in order). The material
/// carries no SCANRIG_displacement: the level is displaced already. The plain and the Draco file
/// share one preparation, and carry `animation` if given, as export_rigged_glb does. Errors: a
/// control without skin or chart, a level that is not a uniform subdivision of `control`, no
/// path, invalid Draco settings, an invalid animation, files that cannot be written.
Status export_level_glb(const TriangleMesh& control, const Skeleton& skeleton,
                        const ReconstructedMesh& level, const DisplacementImage* displacement,
                        const LevelGlbPaths& paths, const GlbExportSettings& settings = {},
                        const DracoLevelSettings& draco = {},
                        const GlbAnimation* animation = nullptr);

/// Skin weights of a mesh bound to `control` (a reconstructed level's binding: face and
/// barycentrics of corners 0 and 1): the corners' weights blended with the barycentrics, the
/// four largest kept and renormalised. Errors: a binding outside `control`, a control without
/// skin.
StatusOr<std::vector<SkinInfluences>> level_skin(
    const TriangleMesh& control, const std::vector<NormalVolumeCoordinates>& binding);

}  // namespace scanrig
