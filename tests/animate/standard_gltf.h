#pragma once
// A generic glTF reader for tests, standing in for a client that knows only core glTF 2.0:
// it reads one mesh primitive (POSITION, NORMAL, TEXCOORD_0, TANGENT, indices; no extension)
// and the material's normalTexture, and nothing else. Renders through it show what a standard
// viewer shows of an exported avatar.
#include <filesystem>

#include "core/status.h"
#include "mesh/triangle_mesh.h"
#include "model/skeleton.h"
#include "render/render.h"

namespace scanrig::testing {

struct StandardPrimitive {
  /// positions, normals, faces; uvs with uv_faces == faces, v = 1 - t (the chart convention);
  /// the skin (JOINTS_0 / WEIGHTS_0 as our joint ids) where the primitive has one.
  TriangleMesh mesh;
  std::vector<Tangent> tangents;  ///< empty without TANGENT
  Image normal_map;               ///< empty (0 x 0) without a normalTexture
  double normal_scale = 1;
};

/// Mesh `mesh_index`'s first primitive of the glb at `path`. Errors: not a glb, an extension
/// the primitive requires (Draco), accessors of unexpected types.
StatusOr<StandardPrimitive> read_standard_primitive(const std::filesystem::path& path,
                                                    int mesh_index = 0);

/// Mean |green difference| between `a` and `b` over the pixels that `a`, `b` and `c` all cover
/// (alpha 255: renders with a transparent background), and how many those are.
double shading_difference(const Image& a, const Image& b, const Image& c, int* pixels);

/// The primitive (with its skin) posed by `pose` as a client skins it: positions by linear blend
/// skinning, normals and tangents turned by the weighted bone rotations and renormalised.
StandardPrimitive pose_primitive(const StandardPrimitive& rest, const Skeleton& skeleton,
                                 const Pose& pose);

}  // namespace scanrig::testing
