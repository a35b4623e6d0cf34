// The baked normal map (animate/normal_map.h) and its tangents (mesh/tangents.h), judged as a
// client that knows only standard glTF sees them: avatar.glb rendered from its POSITION,
// NORMAL, TANGENT, TEXCOORD_0 and normalTexture must look more like the scan than the same
// mesh without the map.
#include "animate/normal_map.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "animate/export_fixtures.h"
#include "animate/export_glb.h"
#include "animate/gltf_validator.h"
#include "animate/standard_gltf.h"
#include "map/control_surface.h"
#include "mesh/measure.h"
#include "mesh/normals.h"
#include "mesh/tangents.h"
#include "reconstruct/reconstruct.h"
#include "render/render.h"

namespace scanrig {
namespace {

namespace fs = std::filesystem;

TEST(Tangents, PlanarGridFollowsTheChartsUAxis) {
  TriangleMesh grid;
  const int n = 4;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      grid.positions.push_back({0.1 * i, 0.1 * j, 0});
      grid.uvs.push_back({0.25 * i, 0.25 * j});
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int v = j * (n + 1) + i;
      grid.faces.push_back({v, v + 1, v + n + 2});
      grid.faces.push_back({v, v + n + 2, v + n + 1});
    }
  grid.uv_faces = grid.faces;
  const std::vector<Vec3> normals(grid.positions.size(), Vec3{0, 0, 1});
  auto t = corner_tangents(grid, normals);
  ASSERT_TRUE(t.ok()) << t.status();
  for (const Tangent& x : t->tangents) {
    EXPECT_NEAR(x.direction.x, 1, 1e-12) << "T = dP/du";
    EXPECT_EQ(x.handedness, 1) << "cross(N, T) = +y = dP/dv";
  }
  // Mirror the chart in u: the tangent turns round and the handedness flips.
  for (Vec2& uv : grid.uvs) uv.x = 1 - uv.x;
  t = corner_tangents(grid, normals);
  ASSERT_TRUE(t.ok());
  for (const Tangent& x : t->tangents) {
    EXPECT_NEAR(x.direction.x, -1, 1e-12);
    EXPECT_EQ(x.handedness, -1);
  }
}

TEST(Tangents, MannequinChartFramesAreOrthonormalWithOneHandedness) {
  const Template tmpl = testing::mannequin_with_chart();
  auto normals = control_vertex_normals(tmpl.mesh);
  ASSERT_TRUE(normals.ok()) << normals.status();
  const auto t = corner_tangents(tmpl.mesh, *normals);
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(t->mixed_handedness_vertices, 0) << "a pelt chart has no mirrored triangles";
  EXPECT_EQ(t->degenerate_vertices, 0);
  for (size_t c = 0; c < t->tangents.size(); ++c) {
    const Tangent& x = t->tangents[c];
    const Vec3 n = (*normals)[tmpl.mesh.faces[c / 3][c % 3]];
    ASSERT_NEAR(norm(x.direction), 1, 1e-9) << "corner " << c;
    ASSERT_NEAR(dot(x.direction, n), 0, 1e-9) << "corner " << c << ": T is orthogonal to N";
    ASSERT_TRUE(x.handedness == 1 || x.handedness == -1);
  }
}

TEST(NormalMap, ZeroDisplacementBakesFlat) {
  const Template tmpl = testing::mannequin_with_chart();
  const auto normals = control_vertex_normals(tmpl.mesh);
  ASSERT_TRUE(normals.ok());
  const auto t = corner_tangents(tmpl.mesh, *normals);
  ASSERT_TRUE(t.ok());
  DisplacementImage zero;
  zero.width = zero.height = 64;
  zero.d_m.assign(64 * 64, 0.0f);
  NormalMapReport report;
  const int size = 512;
  const auto map = bake_normal_map(tmpl.mesh, *normals, *t, zero, {.size = size}, &report);
  ASSERT_TRUE(map.ok()) << map.status();
  EXPECT_GT(report.texels_covered, size * size / 4) << "the chart covers the map";
  // d = 0 is the flat control mesh itself: the texel at a face's centroid, decoded in the frame
  // a shader rebuilds there, is that face's normal.
  double worst = 0, sum = 0;
  int faces = 0;
  for (int32_t f = 0; f < tmpl.mesh.face_count(); ++f) {
    const Vec2 centroid = chart_point(tmpl.mesh, f, 1.0 / 3, 1.0 / 3);
    const int x = std::min(size - 1, int(centroid.x * size));
    const int y = std::min(size - 1, int((1 - centroid.y) * size));
    const Vec2 uv{(x + 0.5) / size, 1 - (y + 0.5) / size};  // the texel's centre
    const Vec2 ab = ChartTriangle::of(tmpl.mesh, f).barycentrics(uv);
    const double w[3] = {ab.x, ab.y, 1 - ab.x - ab.y};
    if (w[0] < 0 || w[1] < 0 || w[2] < 0) continue;  // a face smaller than a texel
    ++faces;
    const Rgba8 p = map->at(x, y);
    const Vec3 e{p.r / 127.5 - 1, p.g / 127.5 - 1, p.b / 127.5 - 1};
    Vec3 n{}, T{};
    for (int k = 0; k < 3; ++k) {
      n += w[k] * (*normals)[tmpl.mesh.faces[f][k]];
      T += w[k] * t->tangents[3 * f + k].direction;
    }
    const Vec3 B = t->tangents[3 * f].handedness * cross(n, T);
    const Vec3 decoded = normalized(e.x * T + e.y * B + e.z * n);
    const double angle = std::acos(std::clamp(dot(decoded, face_normal(tmpl.mesh, f)), -1.0, 1.0));
    worst = std::max(worst, angle);
    sum += angle;
  }
  EXPECT_GT(faces, tmpl.mesh.face_count() * 9 / 10);
  EXPECT_LT(sum / faces, 0.01) << "mean angle to the face normals, rad";
  EXPECT_LT(worst, 0.03) << "largest angle to a face normal, rad (8-bit texels: ~0.008)";
}

TEST(NormalMap, StandardGltfRenderOfTheControlMeshIsCloserToTheScanWithTheMap) {
  const Template tmpl = testing::mannequin_with_chart();
  const DisplacementImage detail = testing::ripple_map(256);
  // The "scan": the detail surface itself, finely subdivided, with its own normals.
  auto scan = reconstruct_level(tmpl.mesh, detail, 3);
  ASSERT_TRUE(scan.ok()) << scan.status();
  compute_vertex_normals(scan->mesh);

  const fs::path out = fs::path(::testing::TempDir()) / "normal_mapped.glb";
  GlbExportSettings gs;
  gs.normal_map_settings.size = 512;
  const Status s = export_rigged_glb(tmpl.mesh, tmpl.skeleton, &detail, nullptr, out.string(), gs);
  ASSERT_TRUE(s.ok()) << s;
  EXPECT_TRUE(testing::passes_gltf_validator_without_warnings(out));
  const auto glb = testing::read_standard_primitive(out);
  ASSERT_TRUE(glb.ok()) << glb.status();
  ASSERT_EQ(glb->tangents.size(), glb->mesh.positions.size()) << "TANGENT per vertex";
  ASSERT_EQ(glb->normal_map.width, 512) << "the normalTexture decodes";

  RenderSettings rs;
  rs.width = 300;
  rs.height = 500;
  rs.background = {0, 0, 0, 0};
  const Camera camera = frame_bounds(compute_bounds(glb->mesh), normalized(Vec3{-0.3, -0.1, -1}),
                                     Camera::Kind::kOrthographic, 0.6, 0.02);
  const auto truth = render_mesh(scan->mesh, camera, rs);
  const auto plain = render_mesh(glb->mesh, camera, rs);
  NormalMapping mapping{&glb->normal_map, glb->tangents, glb->normal_scale};
  const auto mapped = render_mesh(glb->mesh, mapping, camera, rs);
  ASSERT_TRUE(truth.ok() && plain.ok() && mapped.ok());
  int pixels = 0;
  const double without = testing::shading_difference(*plain, *truth, *mapped, &pixels);
  const double with = testing::shading_difference(*mapped, *truth, *plain, &pixels);
  std::printf(
      "shading difference to the scan over %d pixels (grey levels): %.2f without the "
      "normal map, %.2f with it\n",
      pixels, without, with);
  EXPECT_GT(pixels, 4000) << "the silhouettes overlap";
  EXPECT_LT(with, 0.6 * without) << "the normal map brings the shading towards the scan's";
}

}  // namespace
}  // namespace scanrig
