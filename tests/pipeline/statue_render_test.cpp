// avatar.glb as a generic glTF renderer sees it, after `scanrig run` on a synthetic subject and
// on a shared statue: the standard attributes only (POSITION, NORMAL, TANGENT, TEXCOORD_0, the
// skin and normalTexture; SCANRIG_displacement ignored), skinned into the registered pose as a
// client skins it, and rendered beside the scan from four sides. With its normal map the control
// mesh's shading is closer to the scan's than without it (mean grey difference over the pixels
// all three cover).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "animate/gltf_validator.h"
#include "animate/standard_gltf.h"
#include "io/mesh_file.h"
#include "mesh/measure.h"
#include "mesh/normals.h"
#include "model/template.h"
#include "pipeline/pipeline_support.h"
#include "pipeline/run.h"
#include "render/render.h"
#include "support/test_data.h"
#include "synth/synth.h"

namespace scanrig {
namespace {

namespace fs = std::filesystem;

// Mean grey differences to the scan's render, pixel-weighted over the four views.
struct RenderComparison {
  double without_map = 0;
  double with_map = 0;
  int pixels = 0;
};

// The run in `out` (report.json, avatar.glb) of `template_name` against `scan`: avatar.glb read
// as standard glTF, skinned into the registered pose and rendered with and without its normal
// map beside the scan, from four sides around the vertical.
void compare_avatar_with_scan(const fs::path& out, const std::string& template_name,
                              const fs::path& scan_path, RenderComparison* result) {
  // The registered pose from report.json, the glb's primitive skinned into it.
  const nlohmann::json report = testing::read_json_file(out / "report.json");
  ASSERT_TRUE(report.is_object() && report["pose"].contains("vector"));
  const StatusOr<Template> tmpl = load_template(template_name);
  ASSERT_TRUE(tmpl.ok()) << tmpl.status();
  const Pose pose =
      Pose::from_vector(tmpl->skeleton, report["pose"]["vector"].get<std::vector<double>>());
  const auto rest = testing::read_standard_primitive(out / "avatar.glb");
  ASSERT_TRUE(rest.ok()) << rest.status();
  ASSERT_EQ(rest->mesh.skin.size(), rest->mesh.positions.size()) << "the glb's skin";
  ASSERT_EQ(rest->tangents.size(), rest->mesh.positions.size()) << "TANGENT per vertex";
  ASSERT_GT(rest->normal_map.width, 0) << "a normalTexture";
  // Nothing of the scan dropped from the avatar either: the residual layer (a statue's cloth the
  // control mesh does not cover) is one more primitive of the skinned mesh.
  const int64_t layer = report["stages"]["residual"].value("triangles", int64_t{0});
  EXPECT_EQ(report["stages"]["export"]["glb_residual_triangles"].get<int64_t>(), layer);
  if (layer > 0) {
    const nlohmann::json g = testing::glb_json_chunk(out / "avatar.glb");
    ASSERT_EQ(g["meshes"][0]["primitives"].size(), 2u) << "the control mesh and the layer";
    const nlohmann::json& prim = g["meshes"][0]["primitives"][1];
    EXPECT_EQ(g["accessors"][prim["indices"].get<int>()]["count"].get<int64_t>(), 3 * layer);
  }
  const testing::StandardPrimitive posed = testing::pose_primitive(*rest, tmpl->skeleton, pose);

  StatusOr<TriangleMesh> truth = read_mesh(scan_path);
  ASSERT_TRUE(truth.ok()) << truth.status();
  compute_vertex_normals(*truth);
  const Bounds bs = compute_bounds(*truth), bp = compute_bounds(posed.mesh);
  // The skinned glb stands in the scan: within its box (drapery reaches beyond the body) and
  // as tall.
  for (int k = 0; k < 3; ++k) {
    EXPECT_GE(bp.min[k], bs.min[k] - 0.05) << "the skinned glb inside the scan's box, axis " << k;
    EXPECT_LE(bp.max[k], bs.max[k] + 0.05) << "the skinned glb inside the scan's box, axis " << k;
  }
  EXPECT_NEAR(bp.max[1] - bp.min[1], bs.max[1] - bs.min[1], 0.1 * (bs.max[1] - bs.min[1]))
      << "as tall as the scan";

  RenderSettings rs;
  rs.width = 300;
  rs.height = 500;
  rs.background = {0, 0, 0, 0};
  const NormalMapping mapping{&posed.normal_map, posed.tangents, posed.normal_scale};
  double sum_with = 0, sum_without = 0;
  int sum_pixels = 0;
  for (int view = 0; view < 4; ++view) {
    const double a = view * M_PI / 2;
    const Camera camera = frame_bounds(bs, normalized(Vec3{std::sin(a), -0.1, -std::cos(a)}),
                                       Camera::Kind::kOrthographic, 0.6, 0.02);
    const auto scan_image = render_mesh(*truth, camera, rs);
    const auto plain = render_mesh(posed.mesh, camera, rs);
    const auto mapped = render_mesh(posed.mesh, mapping, camera, rs);
    ASSERT_TRUE(scan_image.ok() && plain.ok() && mapped.ok());
    int pixels = 0;
    const double without = testing::shading_difference(*plain, *scan_image, *mapped, &pixels);
    const double with = testing::shading_difference(*mapped, *scan_image, *plain, &pixels);
    std::printf(
        "view %3d deg: %6d pixels, shading difference to the scan %.2f without the normal "
        "map, %.2f with it\n",
        view * 90, pixels, without, with);
    sum_with += with * pixels;
    sum_without += without * pixels;
    sum_pixels += pixels;
  }
  ASSERT_GT(sum_pixels, 0) << "the silhouettes overlap";
  result->without_map = sum_without / sum_pixels;
  result->with_map = sum_with / sum_pixels;
  result->pixels = sum_pixels;
  std::printf("four views, %d pixels: %.2f without the normal map, %.2f with it (grey levels)\n",
              sum_pixels, result->without_map, result->with_map);
}

TEST(StatueRender, NormalMapBringsTheControlMeshsShadingTowardsTheScan) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  // Zenobia (70k vertices; its run takes ~25 s). The Dancing Girl's scan (8k vertices) holds
  // little detail for a map to show: its figures are in the README.
  const fs::path scan = data / "scans_fullbody" / "zenobia_figure.drc";
  const fs::path landmarks = data / "scans_fullbody" / "zenobia_figure.landmarks.json";
  if (!fs::exists(scan) || !fs::exists(landmarks)) GTEST_SKIP() << scan << " is absent";
  const fs::path out = fs::path(::testing::TempDir()) / "statue_render";
  fs::remove_all(out);
  PipelineRequest request;
  request.scan_path = scan.string();
  request.landmarks_path = landmarks.string();
  request.template_name = "mannequin";
  request.out_dir = out.string();
  const StatusOr<PipelineOutcome> outcome = run_pipeline(request, {});
  ASSERT_TRUE(outcome.ok()) << outcome.status();

  RenderComparison c;
  compare_avatar_with_scan(out, "mannequin", scan, &c);
  if (HasFatalFailure()) return;
  EXPECT_GT(c.pixels, 20000) << "the silhouettes overlap";
  EXPECT_LT(c.with_map, 0.9 * c.without_map)
      << "the normal map brings the shading towards the scan's";
}

// A synthetic subject (synth/: folds of 1-10 mm and finer texture along the normal, noise, holes
// and outliers) through run_pipeline at the production map resolution, against its own scan. It
// has synth's default 250k triangles: a 30k-triangle scan holds too little of that detail, and
// there the map does not help (7.18 without, 8.25 with it).
TEST(SyntheticSubjectRender, NormalMapBringsTheControlMeshsShadingTowardsTheScan) {
  const StatusOr<Template> tmpl = load_template("mannequin");
  ASSERT_TRUE(tmpl.ok()) << tmpl.status();
  const fs::path dir = fs::path(::testing::TempDir()) / "synthetic_render";
  fs::remove_all(dir);
  SynthSettings ss;
  ss.seed = 7;
  const StatusOr<Subject> subject = make_subject(*tmpl, ss);
  ASSERT_TRUE(subject.ok()) << subject.status();
  const Status written = write_subject(*subject, tmpl->skeleton, (dir / "subject").string());
  ASSERT_TRUE(written.ok()) << written;
  PipelineRequest request;
  request.scan_path = (dir / "subject" / "scan.drc").string();
  request.landmarks_path = (dir / "subject" / "landmarks.json").string();
  request.template_name = "mannequin";
  request.out_dir = (dir / "out").string();
  // What avatar.glb is made of at production settings; the levels above 1, the adaptive mesh,
  // the pictures and the metrics' precision do not change it.
  request.settings_json = R"({"max_level": 1, "adaptive": {"enabled": false},
      "export": {"pictures": false}, "metrics": {"min_samples": 100000, "samples_per_face": 0.5}})";
  const StatusOr<PipelineOutcome> outcome = run_pipeline(request, {});
  ASSERT_TRUE(outcome.ok()) << outcome.status();

  RenderComparison c;
  compare_avatar_with_scan(dir / "out", "mannequin", dir / "subject" / "scan.drc", &c);
  if (HasFatalFailure()) return;
  EXPECT_GT(c.pixels, 20000) << "the silhouettes overlap";
  EXPECT_LT(c.with_map, 0.8 * c.without_map)
      << "the normal map brings the shading towards the scan's";
}

}  // namespace
}  // namespace scanrig
