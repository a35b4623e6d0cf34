#pragma once
// The scan's detail as a tangent-space normal map over the pelt UVs, for clients that know only
// standard glTF (normalTexture) and ignore the displacement extension.
//
// For each texel inside a control triangle's chart image, the detail surface of the paper's
// reconstruction, S(u) = pc(u) + d(u) nc(u) (Eq. 19-21, map/control_surface.h), is
// differentiated along the chart (central differences one displacement texel apart, d sampled
// bilinearly as reconstruct_level does), and its normal N = dS/du x dS/dv is written in the
// tangent frame a glTF shader rebuilds at that texel: the interpolated vertex normal nc, the
// interpolated MikkTSpace tangent T (mesh/tangents.h) and B = w cross(nc, T), solved exactly
// (N = x T + y B + z nc), so a shader that does normalize(T x + B y + nc z) recovers N. Stored
// as RGB = (x, y, z) / 2 + 1/2 (glTF: +X right, +Y up = +v, +Z out). Texels outside every
// triangle are grown from their neighbours for `dilation_texels` (so filtering at the chart's
// border does not pull in the flat background), the rest are flat (128, 128, 255).
//
//   SCANRIG_ASSIGN_OR_RETURN(CornerTangents t, corner_tangents(control, normals));
//   SCANRIG_ASSIGN_OR_RETURN(Image map, bake_normal_map(control, normals, t, image, {}));
#include <cstdint>
#include <string>
#include <vector>

#include "core/status.h"
#include "map/displacement_image.h"
#include "mesh/tangents.h"
#include "mesh/triangle_mesh.h"
#include "render/render.h"

namespace scanrig {

/// A control face's corners in the chart, inverted: the barycentrics (a, b) of corners 0 and 1
/// (Eq. 21's parameters) at a chart position, extrapolated linearly outside the triangle.
struct ChartTriangle {
  bool valid = false;  ///< false: degenerate in the chart
  Vec2 origin;         ///< corner 2's UV
  double j00 = 0, j01 = 0, j10 = 0, j11 = 0;

  static ChartTriangle of(const TriangleMesh& control, int32_t face);
  Vec2 barycentrics(Vec2 uv) const {
    const Vec2 r = uv - origin;
    return {j00 * r.x + j01 * r.y, j10 * r.x + j11 * r.y};
  }
};

struct NormalMapSettings {
  /// Texels a side. 1024 keeps detail down to ~2 mm on a 1.8 m subject's pelt; the map costs
  /// 4 bytes a texel before PNG compression and ~0.1 s to bake per million texels.
  int size = 1024;
  /// Texels grown outward from the chart's triangles: enough for bilinear filtering and two
  /// mip levels at a seam.
  int dilation_texels = 4;

  Status validate() const;
};

struct NormalMapReport {
  int64_t texels_covered = 0;  ///< inside a control triangle's chart image
  /// Mean angle between the detail normal and the interpolated control normal, rad: how much
  /// the map changes the shading (0 for a zero displacement).
  double mean_tilt_rad = 0;
  double seconds = 0;
};

/// Bakes `image` over `control` (with its chart) into a normal map, row 0 at the top (the
/// displacement image's texel convention). `normals` as the normal volume uses them
/// (control_vertex_normals); `tangents` from corner_tangents(control, normals). Errors: invalid
/// settings, an empty image, sizes that do not match the mesh.
StatusOr<Image> bake_normal_map(const TriangleMesh& control, const std::vector<Vec3>& normals,
                                const CornerTangents& tangents, const DisplacementImage& image,
                                const NormalMapSettings& settings = {},
                                NormalMapReport* report = nullptr);

/// The map every file of one avatar shares: baked once, embedded in each.
struct BakedNormalMap {
  Image image;
  std::vector<unsigned char> png;  ///< 8-bit RGB PNG of `image`
  NormalMapReport report;
};

/// bake_normal_map with control_vertex_normals and corner_tangents of `control`, encoded as a
/// PNG in memory. Errors: as bake_normal_map, a control without usable normals, a PNG that
/// cannot be encoded.
StatusOr<BakedNormalMap> bake_control_normal_map(const TriangleMesh& control,
                                                 const DisplacementImage& image,
                                                 const NormalMapSettings& settings);

}  // namespace scanrig
