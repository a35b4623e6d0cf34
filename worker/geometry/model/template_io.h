#pragma once
// Rigged glTF 2.0 binaries and the template file pair NAME.glb + NAME.template.json
// (format: model/TEMPLATE_FORMAT.md). write_template / read_template / load_template are
// declared in model/template.h; this header adds the glb layer they are built on, which the
// product's rigged export reuses.
//
// glTF wants one UV per vertex, our meshes index UVs separately (a seam vertex has several), so
// the writer emits one glTF vertex per distinct (position, UV) corner pair and returns that map;
// the template sidecar stores it so the reader can weld the seam back into one 3D vertex.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/status.h"
#include "mesh/triangle_mesh.h"
#include "model/skeleton.h"

namespace scanrig {

struct RiggedGlbOptions {
  /// Local rotation of each joint node relative to the rest pose, in JointId order; empty for
  /// the rest pose. The inverse bind matrices always describe the rest pose, so a viewer shows
  /// the mesh skinned into this pose (how a posed avatar is exported).
  std::vector<Mat3> joint_rotations;
  std::string mesh_name = "control_mesh";
  /// Written to asset.generator.
  std::string generator = "scanrig";
};

/// glTF vertex i is corner (position[i], uv[i]) of the source mesh (uv[i] = -1 without UVs).
struct GlbVertexMap {
  std::vector<int32_t> position;
  std::vector<int32_t> uv;
};

/// Writes `mesh` (positions, normals, uvs, skin; faces as one triangle primitive) skinned to the
/// 17-joint `skeleton`: joint nodes named by H-Anim joint name, parented as in the skeleton,
/// local translation = offset from the parent joint, inverse bind matrices of the rest pose.
/// TEXCOORD_0 = (u, 1 - v) (glTF's texture origin is the top-left corner).
StatusOr<GlbVertexMap> write_rigged_glb(const TriangleMesh& mesh, const Skeleton& skeleton,
                                        const std::string& path,
                                        const RiggedGlbOptions& options = {});

struct GlbLimits {
  int64_t max_bytes = 256 << 20;
  int64_t max_vertices = 5'000'000;
};

/// A rigged glb as stored: one vertex per glTF vertex (uv_faces == faces when it has UVs).
struct RiggedGlb {
  TriangleMesh mesh;
  /// Rest-pose joint centres (from the inverse bind matrices) and parents (from the node tree),
  /// in JointId order.
  std::array<Vec3, kJointCount> joint_rest_positions{};
  std::array<int, kJointCount> joint_parents{};
};

/// Reads and checks a glb written by write_rigged_glb or any exporter that follows the same
/// conventions: one mesh with one triangle primitive, FLOAT positions, normals and
/// TEXCOORD_0, JOINTS_0/WEIGHTS_0 (more influence sets are refused), a skin whose joints are
/// the 17 H-Anim joints, inverse bind matrices that are pure translations.
StatusOr<RiggedGlb> read_rigged_glb(const std::string& path, const GlbLimits& limits = {});

/// Welds a glb's split vertices back into a seam-aware mesh with `map` (from the sidecar).
StatusOr<TriangleMesh> weld_glb_vertices(const TriangleMesh& split, const GlbVertexMap& map);

}  // namespace scanrig
