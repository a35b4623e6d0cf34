#pragma once
// A generic glTF reader for tests, standing in for a client that knows only core glTF 2.0:
// it reads one mesh primitive (POSITION, NORMAL, TEXCOORD_0, TANGENT, indices; no extension)
// and the material's normalTexture, and nothing else. Renders through it show what a standard
// viewer shows of an exported avatar.
#include <filesystem>

#include "core/status.h"
#include "mesh/triangle_mesh.h"
#include "render/render.h"

namespace scanrig::testing {

struct StandardPrimitive {
  /// positions, normals, faces; uvs with uv_faces == faces, v = 1 - t (the chart convention).
  TriangleMesh mesh;
  std::vector<Tangent> tangents;  ///< empty without TANGENT
  Image normal_map;               ///< empty (0 x 0) without a normalTexture
  double normal_scale = 1;
};

/// Mesh `mesh_index`'s first primitive of the glb at `path`. Errors: not a glb, an extension
/// the primitive requires (Draco), accessors of unexpected types.
StatusOr<StandardPrimitive> read_standard_primitive(const std::filesystem::path& path,
                                                    int mesh_index = 0);

}  // namespace scanrig::testing
