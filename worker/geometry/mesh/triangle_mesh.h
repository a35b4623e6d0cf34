#pragma once
// The pipeline's surface types: plain arrays, cheap to include, cheap to copy into a report.
//
// Design note: the issue asked for a mesh type "on OpenMesh". The pipeline's hot loops (fit,
// map, evaluate) want flat arrays and every stage header includes this file, while OpenMesh's
// TriMesh header costs ~2 s per translation unit. So the data lives here as arrays, and the
// topology queries that want half-edges (manifoldness, boundaries, components) build an
// OpenMesh mesh inside their .cpp through mesh/openmesh_adapter.h.
#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/vec.h"

namespace scanrig {

using Face = std::array<int32_t, 3>;

/// Up to four bone influences per vertex (glTF JOINTS_0 / WEIGHTS_0). Unused slots have
/// weight 0 and bone 0. Valid weights are >= 0 and sum to 1.
struct SkinInfluences {
  static constexpr int kMaxInfluences = 4;
  std::array<int32_t, kMaxInfluences> bone{0, 0, 0, 0};
  std::array<double, kMaxInfluences> weight{0, 0, 0, 0};
};

struct Rgba8 {
  uint8_t r = 0, g = 0, b = 0, a = 255;
  friend constexpr bool operator==(Rgba8, Rgba8) = default;
};

/// An indexed triangle mesh in metres. Every per-vertex array is either empty or has one entry
/// per position; `uv_faces` is either empty or has one entry per face.
struct TriangleMesh {
  std::vector<Vec3> positions;
  std::vector<Face> faces;  ///< counter-clockwise seen from outside

  std::vector<Vec3> normals;  ///< per vertex, unit length

  /// UVs are indexed separately from positions so that a seam (one 3D vertex, two places in
  /// the chart) needs no duplicated vertex: corner k of face f has UV uvs[uv_faces[f][k]].
  std::vector<Vec2> uvs;
  std::vector<Face> uv_faces;

  std::vector<SkinInfluences> skin;  ///< per vertex
  std::vector<Rgba8> colors;         ///< per vertex
  /// Named per-vertex scalars ("displacement_m", "error_m", ...).
  std::map<std::string, std::vector<double>> scalars;

  int32_t vertex_count() const { return static_cast<int32_t>(positions.size()); }
  int32_t face_count() const { return static_cast<int32_t>(faces.size()); }
  bool has_normals() const { return !normals.empty(); }
  bool has_uvs() const { return !uv_faces.empty(); }
  bool has_skin() const { return !skin.empty(); }
  bool has_colors() const { return !colors.empty(); }
};

/// Unorganised scan points in metres, optionally with unit normals and colours.
struct PointCloud {
  std::vector<Vec3> positions;
  std::vector<Vec3> normals;  ///< empty or one per point
  std::vector<Rgba8> colors;  ///< empty or one per point

  int64_t size() const { return static_cast<int64_t>(positions.size()); }
  bool has_normals() const { return !normals.empty(); }
};

/// Axis-aligned bounding box. An empty box has min > max.
struct Bounds {
  Vec3 min{1e300, 1e300, 1e300};
  Vec3 max{-1e300, -1e300, -1e300};
  bool empty() const { return min.x > max.x; }
  Vec3 size() const { return empty() ? Vec3{} : max - min; }
  Vec3 center() const { return 0.5 * (min + max); }
  double diagonal() const { return empty() ? 0.0 : norm(max - min); }
};

}  // namespace scanrig
