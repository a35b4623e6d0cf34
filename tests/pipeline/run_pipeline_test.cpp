// The whole pipeline on a small synthetic subject, and its export stage: avatar.glb
// passes the Khronos glTF-Validator, the preview pictures exist with the expected sizes and
// show the subject, and every file the run leaves is listed in the outcome's artifacts (the
// worker uploads the folder, the service lists the artifacts: the two must agree).
#include "pipeline/run.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "animate/animate_result.h"
#include "animate/export_glb.h"
#include "animate/gait_cycle.h"
#include "animate/gltf_clients.h"
#include "animate/gltf_validator.h"
#include "fit/mesh_quality.h"
#include "mesh/measure.h"
#include "model/kinematics.h"
#include "model/template.h"
#include "pipeline/export.h"
#include "pipeline/pipeline_support.h"
#include "pipeline/settings.h"
#include "synth/garment.h"
#include "synth/synth.h"

namespace scanrig {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

Image read_picture(const fs::path& path) {
  StatusOr<Image> image = read_png(path.string());
  EXPECT_TRUE(image.ok()) << path << ": " << image.status();
  return image.ok() ? *image : Image();
}

const Rgba8 kWhite{255, 255, 255, 255};

TEST(RunPipeline, MannequinSubjectGivesAValidAvatarAndPreviewPictures) {
  const StatusOr<Template> tmpl = load_template("mannequin");
  ASSERT_TRUE(tmpl.ok()) << tmpl.status();
  const fs::path dir = fs::path(::testing::TempDir()) / "run_pipeline_mannequin";
  fs::remove_all(dir);
  testing::write_small_subject(*tmpl, dir / "subject", 11);
  if (HasFatalFailure()) return;

  PipelineRequest request;
  request.scan_path = (dir / "subject" / "scan.drc").string();
  request.landmarks_path = (dir / "subject" / "landmarks.json").string();
  request.template_name = "mannequin";
  request.out_dir = (dir / "out").string();
  request.settings_json = testing::kFastPipelineSettings;
  const StatusOr<PipelineOutcome> outcome = run_pipeline(request, {});
  ASSERT_TRUE(outcome.ok()) << outcome.status();
  const fs::path out = request.out_dir;

  // Every file in the folder is an artifact and every artifact is a file: no temporaries left.
  std::vector<std::string> on_disk;
  for (const auto& e : fs::directory_iterator(out)) on_disk.push_back(e.path().filename());
  std::vector<std::string> listed = outcome->artifacts;
  std::sort(on_disk.begin(), on_disk.end());
  std::sort(listed.begin(), listed.end());
  EXPECT_EQ(on_disk, listed) << "the output folder and the outcome's artifacts disagree";
  EXPECT_EQ(outcome->artifacts.front(), "report.json") << "report.json first";
  const std::vector<std::string> exported = {"preview_fitted.png",     "preview_levels.png",
                                             "preview_heatmap_L3.png", "preview_displacement.png",
                                             "normal_map.png",         "avatar.glb",
                                             "avatar_L1.glb",          "avatar_L1.draco.glb",
                                             "avatar_L2.glb",          "avatar_L2.draco.glb",
                                             "avatar_L3.glb",          "avatar_L3.draco.glb"};
  for (const std::string& name : exported) {
    EXPECT_NE(std::find(listed.begin(), listed.end(), name), listed.end())
        << name << " is not among the artifacts";
  }

  // report.json: the export stage with its files and timings.
  const json report = testing::read_json_file(out / "report.json");
  ASSERT_TRUE(report.is_object()) << "report.json parses";
  ASSERT_TRUE(report["stages"].contains("export")) << "report.json has the export stage";
  const json& stage = report["stages"]["export"];
  EXPECT_EQ(stage["files"].get<std::vector<std::string>>(), exported) << "export files";
  EXPECT_GT(stage["seconds_total"].get<double>(), 0) << "export timing";
  EXPECT_TRUE(stage["glb_has_displacement"].get<bool>()) << "a mesh scan has a displacement map";
  EXPECT_LT(stage["unpose_residual_m"].get<double>(), 1e-6)
      << "inverse skinning reproduces the fitted mesh";
  EXPECT_EQ(stage["level_pictures"].get<int>(), 5) << "levels 0-4";
  // The fit stage: the surface refinement ran, and the fitted mesh against the template.
  const json& fit_stage = report["stages"]["fit"];
  EXPECT_GT(fit_stage["surface_refine_iterations"].get<int>(), 0) << "surface refinement ran";
  const json& vs_template = fit_stage["quality_against_template"];
  EXPECT_EQ(vs_template["flipped_triangles"].get<int>(), 0) << "flips against the template";
  EXPECT_TRUE(vs_template["has_uvs"].get<bool>()) << "the fitted mesh keeps the pelt chart";
  EXPECT_GE(vs_template["min_angle_deg"].get<double>(),
            0.5 * measure_mesh_quality(tmpl->mesh, tmpl->mesh).min_angle_deg)
      << "the fold guard keeps half the template's smallest angle";

  // avatar.glb: valid glTF, rigged, with our extension (used, not required) on its material
  // and the baked normal map as its standard normalTexture.
  EXPECT_TRUE(testing::passes_gltf_validator_without_warnings(out / "avatar.glb"));
  const json g = testing::glb_json_chunk(out / "avatar.glb");
  ASSERT_FALSE(g.is_discarded()) << "avatar.glb has a JSON chunk";
  ASSERT_EQ(g["skins"].size(), 1u) << "one skin";
  EXPECT_EQ(g["skins"][0]["joints"].size(), size_t(kJointCount)) << "the 17 joints";
  ASSERT_EQ(g["materials"].size(), 1u);
  EXPECT_TRUE(g["materials"][0]["extensions"].contains(kDisplacementExtension))
      << "the displacement extension on the material";
  EXPECT_TRUE(g["materials"][0].contains("normalTexture")) << "the baked normal map";
  EXPECT_FALSE(g.contains("extensionsRequired")) << "a loader ignoring it still loads the mesh";
  EXPECT_EQ(g["images"].size(), 2u) << "the displacement image and the normal map are embedded";
  EXPECT_GT(stage["normal_map_mean_tilt_rad"].get<double>(), 0.01) << "the map has detail";

  // avatar_L<n>(.draco).glb: one level per file, plain and Draco, valid without warnings (the
  // Draco ones checked decompressed too).
  for (int level = 1; level <= 3; ++level) {
    for (const std::string suffix : {".glb", ".draco.glb"}) {
      const fs::path file = out / ("avatar_L" + std::to_string(level) + suffix);
      EXPECT_TRUE(testing::passes_gltf_validator_decompressed(file)) << file;
      const json lg = testing::glb_json_chunk(file);
      ASSERT_FALSE(lg.is_discarded()) << file << " has a JSON chunk";
      EXPECT_EQ(lg["meshes"].size(), 1u) << file << ": one level";
      EXPECT_EQ(lg.contains("extensionsRequired"), suffix == ".draco.glb")
          << file << ": Draco only where compressed";
    }
  }
  EXPECT_EQ(stage["levels_glb_triangles"].get<int64_t>(), tmpl->mesh.face_count() * (4 + 16 + 64))
      << "levels 1-3 of the mannequin: 4, 16 and 64 triangles per control triangle";

  // The glb is in the rest pose, unposed as `scanrig animate` unposes: its POSITION bounds are
  // those of load_animatable_result's rest control mesh (fitted.obj stores floats).
  const StatusOr<AnimatableResult> rest = load_animatable_result(out.string());
  ASSERT_TRUE(rest.ok()) << rest.status();
  const Bounds b = compute_bounds(rest->rest_control);
  const int position = g["meshes"][0]["primitives"][0]["attributes"]["POSITION"].get<int>();
  const json& accessor = g["accessors"][position];
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(accessor["min"][k].get<double>(), b.min[k], 1e-5) << "rest-pose min, axis " << k;
    EXPECT_NEAR(accessor["max"][k].get<double>(), b.max[k], 1e-5) << "rest-pose max, axis " << k;
  }

  // Both directions, coverage and the verdict, per level and for the job.
  ASSERT_TRUE(report.contains("levels")) << "report.json has the per-level table";
  for (const json& row : report["levels"]) {
    const std::string level = row["level"];
    EXPECT_GT(row["metrics"]["backward"]["samples"].get<int64_t>(), 0)
        << level << ": scan -> reconstruction measured";
    ASSERT_TRUE(row.contains("coverage_5mm")) << level << ": coverage in the row";
    EXPECT_GE(row["coverage_5mm"].get<double>(), row["coverage_1mm"].get<double>())
        << level << ": within 5 mm includes within 1 mm";
    EXPECT_EQ(row["coverage_1mm"], row["metrics"]["backward"]["within_1mm_fraction"])
        << level << ": coverage is the scan's share within 1 mm";
    EXPECT_GE(row["unmapped_area_fraction"].get<double>(), 0) << level;
  }
  const json& l3 = report["levels"][3];
  EXPECT_GT(l3["coverage_5mm"].get<double>(), 0.99) << "L3 explains a plain subject";
  EXPECT_LT(report["stages"]["map"]["unmapped_area_fraction"].get<double>(), 0.01)
      << "a plain subject lies within the normal volumes";
  ASSERT_TRUE(report["stages"].contains("residual")) << "report.json has the residual layer";
  EXPECT_LT(report["stages"]["residual"]["area_fraction"].get<double>(), 0.01)
      << "a plain subject leaves (almost) nothing to the residual layer";
  ASSERT_TRUE(report.contains("garment")) << "report.json says which control mesh was used";
  EXPECT_EQ(report["garment"]["variant"], "body") << report["garment"]["evidence"];
  EXPECT_LT(report["garment"]["leg_bridge_area_fraction"].get<double>(), 0.005)
      << "nothing joins a plain subject's legs";
  for (const json& side : report["garment"]["arm_bridges"]) {
    EXPECT_LT(side["area_fraction"].get<double>(), 0.005) << "nothing joins an arm to the torso";
  }
  EXPECT_FALSE(report["garment"].contains("tried")) << "no variant was built";
  EXPECT_EQ(report["stages"]["decode"]["template"], "mannequin");
  ASSERT_TRUE(report.contains("poor_fit")) << "report.json has the verdict";
  EXPECT_FALSE(report["poor_fit"].get<bool>())
      << "a plain synthetic subject is a good fit: " << report["poor_fit_reason"];
  EXPECT_EQ(report["verdict"]["level"], 3) << "the verdict judges level 3";

  // The pictures: sizes, and the subject is in them.
  const Image fitted = read_picture(out / "preview_fitted.png");
  EXPECT_EQ(fitted.width, 288) << "a view is 3/4 of picture_height wide";
  EXPECT_EQ(fitted.height, 384) << "picture_height";
  const double silhouette = testing::covered_fraction(fitted, kWhite);
  EXPECT_GT(silhouette, 0.08) << "the fitted subject fills a plausible part of the frame";
  EXPECT_LT(silhouette, 0.6) << "the fitted subject fills a plausible part of the frame";
  EXPECT_NEAR(silhouette * fitted.width * fitted.height,
              stage["pixels_covered_fitted"].get<double>(), 1.0)
      << "the picture is the render the report counts";

  const Image levels = read_picture(out / "preview_levels.png");
  EXPECT_EQ(levels.width, 5 * 288) << "five views side by side";
  EXPECT_EQ(levels.height, 384);
  for (int l = 0; l < 5 && levels.width == 5 * 288; ++l) {
    const double c = testing::covered_fraction(levels, kWhite, l * 288, (l + 1) * 288);
    EXPECT_NEAR(c, silhouette, 0.15 * silhouette)
        << "level " << l << " covers about what the control mesh covers (same camera)";
  }

  const Image heat = read_picture(out / "preview_heatmap_L3.png");
  EXPECT_EQ(heat.width, 288);
  EXPECT_EQ(heat.height, 384);
  int64_t blue = 0, warm = 0;
  for (const Rgba8& p : heat.pixels) {
    blue += p.b > p.r + 60;
    warm += p.r > p.b + 60;
  }
  EXPECT_GT(blue, 0.02 * heat.pixels.size()) << "most of the surface is close (blue)";
  EXPECT_GT(warm, 0) << "the largest errors saturate towards red";

  const Image map = read_picture(out / "preview_displacement.png");
  EXPECT_EQ(map.width, 512) << "a 512^2 map is shown as is";
  EXPECT_EQ(map.height, 512);
  int64_t background = 0;
  double sum = 0, sum2 = 0;
  for (const Rgba8& p : map.pixels) {
    if (p.r != p.g || p.g != p.b) {  // the pale background is not grey
      ++background;
      continue;
    }
    sum += p.r;
    sum2 += double(p.r) * p.r;
  }
  const double n = map.pixels.size() - background;
  ASSERT_GT(n, 0.2 * map.pixels.size()) << "the chart covers a good part of the map";
  EXPECT_GT(background, 0) << "texels off the chart are background";
  const double mean = sum / n, sd = std::sqrt(std::max(0.0, sum2 / n - mean * mean));
  EXPECT_NEAR(mean, 128, 30) << "d = 0 is mid grey and the detail is about zero-mean";
  EXPECT_GT(sd, 10) << "the map shows detail, not a flat grey";

  // The clients a user has read every glb: assimp as written, three.js (with Draco) without a
  // console error. Last, so that a machine without them skips only this.
  std::vector<fs::path> glbs;
  for (const std::string& name : exported)
    if (name.size() > 4 && name.compare(name.size() - 4, 4, ".glb") == 0)
      glbs.push_back(out / name);
  ASSERT_EQ(glbs.size(), 7u) << "avatar.glb and three levels, plain and Draco";
  const std::string missing = testing::expect_clients_load(glbs);
  if (!missing.empty()) GTEST_SKIP() << "glTF clients not run: " << missing;
}

// A synthetic subject of 30 000 triangles in `garment`, written to TempDir()/name/subject;
// the folder, or "" on failure.
fs::path write_garment_subject(GarmentKind garment, uint64_t seed, const std::string& name) {
  const StatusOr<Template> tmpl = load_template("mannequin");
  EXPECT_TRUE(tmpl.ok()) << tmpl.status();
  if (!tmpl.ok()) return {};
  const fs::path dir = fs::path(::testing::TempDir()) / name;
  fs::remove_all(dir);
  SynthSettings ss;
  ss.seed = seed;
  ss.target_triangles = 30'000;
  ss.garment = garment;
  const StatusOr<Subject> subject = make_subject(*tmpl, ss);
  EXPECT_TRUE(subject.ok()) << subject.status();
  if (!subject.ok()) return {};
  const Status written = write_subject(*subject, tmpl->skeleton, (dir / "subject").string());
  EXPECT_TRUE(written.ok()) << written;
  return written.ok() ? dir : fs::path();
}

// The pipeline to level 3 (no export) on the subject in `dir`, into dir/out_name, with the
// garment variants on or off; its report.json.
json run_on_garment_subject(const fs::path& dir, bool variants, const std::string& out_name,
                            bool vector_displacement = false, bool wrap = false) {
  json settings = json::parse(testing::kFastPipelineSettings);
  settings["vector_displacement"]["enabled"] = vector_displacement;
  settings["max_level"] = 3;
  settings["export"]["glb"] = false;
  settings["export"]["pictures"] = false;
  settings["garment"]["enabled"] = variants;
  settings["garment"]["try_wrap"] = wrap;
  PipelineRequest request;
  request.scan_path = (dir / "subject" / "scan.ply").string();  // with the region labels
  request.landmarks_path = (dir / "subject" / "landmarks.json").string();
  request.template_name = "mannequin";
  request.out_dir = (dir / out_name).string();
  request.settings_json = settings.dump();
  const StatusOr<PipelineOutcome> outcome = run_pipeline(request, {});
  EXPECT_TRUE(outcome.ok()) << outcome.status();
  return testing::read_json_file(dir / out_name / "report.json");
}

// A robe that joins the legs: the body leaves it to the residual layer; the robe variant,
// chosen from that evidence, carries it on the control surface and its map, and the result
// still animates (the variant is rebuilt from the report).
TEST(RunPipeline, RobeSubjectGetsTheRobeVariant) {
  const fs::path dir = write_garment_subject(GarmentKind::kRobe, 3, "run_pipeline_robe");
  ASSERT_FALSE(dir.empty());
  const auto run = [&](bool variants, const std::string& name) {
    return run_on_garment_subject(dir, variants, name);
  };
  const json body = run(false, "body");
  const json robe = run(true, "robe");
  ASSERT_TRUE(body.contains("levels") && robe.contains("levels"));

  EXPECT_EQ(body["garment"]["variant"], "body");
  EXPECT_GT(body["garment"]["leg_bridge_area_fraction"].get<double>(), 0.1)
      << "the body leaves the cloth between the legs outside its normal volumes";
  ASSERT_EQ(robe["garment"]["variant"], "robe") << robe["garment"].dump();
  EXPECT_EQ(robe["garment"]["variant_template"], "mannequin_robe");
  const double body_residual = body["stages"]["residual"]["area_fraction"].get<double>();
  const double robe_residual = robe["stages"]["residual"]["area_fraction"].get<double>();
  EXPECT_LT(robe_residual, 0.05) << "the robe is carried by the control surface";
  EXPECT_LT(robe_residual, 0.25 * body_residual) << "the body left " << body_residual;

  const json& b3 = body["levels"][3]["metrics"];
  const json& r3 = robe["levels"][3]["metrics"];
  EXPECT_LT(r3["forward"]["mean_m"].get<double>(), b3["forward"]["mean_m"].get<double>())
      << "no legs hidden inside the robe";
  EXPECT_LT(r3["backward"]["rms_m"].get<double>(), 1.2 * b3["backward"]["rms_m"].get<double>())
      << "the map holds the robe about as well as the layer of scan triangles did";
  EXPECT_GT(robe["levels"][3]["coverage_5mm"].get<double>(), 0.99);
  ASSERT_TRUE(r3["backward_by_region"].contains("garment")) << "the scan's labels are read";
  EXPECT_GT(r3["backward_by_region"]["garment"]["within_1mm_fraction"].get<double>(), 0.9)
      << "the robe's surface (truth labels) within 1 mm of L3";

  const StatusOr<AnimatableResult> animatable = load_animatable_result((dir / "robe").string());
  ASSERT_TRUE(animatable.ok()) << animatable.status();
  EXPECT_EQ(animatable->template_name, "mannequin_robe");
  EXPECT_LT(animatable->unpose_residual_m, 1e-5) << "the variant's skin unposes the fitted mesh";
}

// The scan's wrap as one more candidate (pipeline/wrap_control.h): a genus-0 control mesh on
// the robe, rigged from the fitted body, compared like the variants; whichever is chosen, the
// result animates (a chosen wrap is read back from the result folder).
TEST(RunPipeline, RobeSubjectTriesTheWrapAndTheChoiceAnimates) {
  const fs::path dir = write_garment_subject(GarmentKind::kRobe, 3, "run_pipeline_robe_wrap");
  ASSERT_FALSE(dir.empty());
  const json report = run_on_garment_subject(dir, true, "out", false, /*wrap=*/true);
  const json& garment = report["garment"];
  const json* wrap = nullptr;
  for (const json& t : garment["tried"]) {
    if (t["variant"] == "wrap") wrap = &t;
  }
  ASSERT_NE(wrap, nullptr) << garment.dump();
  ASSERT_TRUE(wrap->contains("template")) << "the wrap was built: " << wrap->dump();
  EXPECT_EQ((*wrap)["template"], "mannequin_wrap");
  EXPECT_LT((*wrap)["unpose_residual_m"].get<double>(), 1e-5) << "its skin unposes it";
  // The synthetic robe is a sheet with the legs inside, open at the hem: the legs the scan sees
  // under it are no part of the wrap and go to the residual layer (12.7 % of the area, seed 3).
  EXPECT_LT((*wrap)["residual_area_fraction"].get<double>(),
            garment["body_residual_area_fraction"].get<double>())
      << "the wrap holds more of the robe than the body";
  std::printf("chosen %s; wrap fit rms %.2f mm, residual %.2f %%; L3 forward %.3f mm\n",
              garment["variant"].get<std::string>().c_str(),
              1e3 * (*wrap)["fit_rms_m"].get<double>(),
              100 * (*wrap)["residual_area_fraction"].get<double>(),
              1e3 * report["levels"][3]["metrics"]["forward"]["mean_m"].get<double>());
  const StatusOr<AnimatableResult> animatable = load_animatable_result((dir / "out").string());
  ASSERT_TRUE(animatable.ok()) << animatable.status();
  EXPECT_LT(animatable->unpose_residual_m, 1e-5);
  if (garment["variant"] == "wrap") {
    EXPECT_EQ(animatable->template_name, "mannequin_wrap");
    EXPECT_TRUE(fs::exists(dir / "out" / "mannequin_wrap.glb"));
  }
}

// A cape over the left arm: the body leaves the cloth between arm and torso to the residual
// layer, so the arm web is tried on that side, registered, fitted and mapped; the synthetic
// cape hangs open in front of the arm as a sheet, which the web's closed slab does not follow
// (its front lies inside the sheet with no scan surface to map to), so its fit lies further
// from the scan and the body's result stands, unchanged.
TEST(RunPipeline, CapeSubjectTriesTheArmWebAndKeepsWhatFitsBetter) {
  const fs::path dir = write_garment_subject(GarmentKind::kCape, 2, "run_pipeline_cape");
  ASSERT_FALSE(dir.empty());
  const json report = run_on_garment_subject(dir, true, "out", /*vector_displacement=*/true);
  const json& garment = report["garment"];
  EXPECT_GT(garment["arm_bridges"][0]["area_fraction"].get<double>(), 0.1)
      << "the cape spans the left arm and the torso";
  EXPECT_TRUE(garment["arm_bridges"][0]["indicated"].get<bool>()) << garment["evidence"];
  EXPECT_FALSE(garment["arm_bridges"][1]["indicated"].get<bool>()) << "nothing on the right";
  ASSERT_EQ(garment["tried"].size(), 1u) << garment.dump();
  const json& web = garment["tried"][0];
  EXPECT_EQ(web["template"], "mannequin_web_l");
  EXPECT_GE(web["arm_web_reach"][0].get<double>(), 1.0);
  EXPECT_LT(web["residual_area_fraction"].get<double>(),
            garment["body_residual_area_fraction"].get<double>())
      << "the web takes some of the cloth onto the control surface";
  EXPECT_GT(web["fit_rms_m"].get<double>(), 1.4 * garment["body_fit_rms_m"].get<double>())
      << "but lies further from the scan";
  EXPECT_FALSE(web["kept_against_body"].get<bool>());
  EXPECT_EQ(garment["variant"], "body") << garment["reason"];
  EXPECT_EQ(report["stages"]["decode"]["template"], "mannequin");
  EXPECT_FALSE(garment.contains("variant_template")) << "nothing of the variant is used";

  // The vector map beside the scalar one (map/vector_displacement.h): where the cape hangs
  // beside the arm, texels move onto it; its levels are evaluated like the scalar map's.
  ASSERT_TRUE(report.contains("vector_displacement"));
  const json& bake = report["vector_displacement"]["bake"];
  EXPECT_GT(bake["snapped_texels"].get<int64_t>(), 0);
  EXPECT_LE(bake["snapped_texels"].get<int64_t>() + bake["unreached_texels"].get<int64_t>(),
            bake["chart_texels"].get<int64_t>());
  const json& vector_levels = report["vector_displacement"]["levels"];
  ASSERT_EQ(vector_levels.size(), report["levels"].size()) << "L0-L3 (no adaptive here)";
  for (size_t l = 0; l < vector_levels.size(); ++l) {
    EXPECT_EQ(vector_levels[l]["triangles"], report["levels"][l]["triangles"]) << "L" << l;
  }
  const json& s3 = report["levels"][3]["metrics"];
  const json& v3 = vector_levels[3]["metrics"];
  EXPECT_LT(v3["backward"]["mean_m"].get<double>(), s3["backward"]["mean_m"].get<double>())
      << "the cape's overhang is reached beside the normal";
  EXPECT_LT(v3["forward"]["mean_m"].get<double>(), 1.02 * s3["forward"]["mean_m"].get<double>());
  EXPECT_TRUE(fs::exists(dir / "out" / "displacement_vector.exr"));
}

// The stage on its own, as for a point-cloud scan (no map): the rest-pose avatar without the
// extension and the posed picture, and the unposing inverts the template's skinning exactly.
TEST(ExportStage, WithoutAMapWritesTheRiggedAvatarAndThePosedPicture) {
  const StatusOr<Template> tmpl = load_template("mannequin");
  ASSERT_TRUE(tmpl.ok()) << tmpl.status();
  Pose pose = Pose::rest(tmpl->skeleton);
  pose.dofs[tmpl->skeleton.dof_offset(kLElbow)] = 0.5;
  pose.dofs[tmpl->skeleton.dof_offset(kRShoulder)] = 0.3;
  pose.lengths_m[kThigh] *= 1.05;
  pose.root_translation = {0.2, 0.0, -0.1};
  const TriangleMesh posed = pose_mesh(tmpl->skeleton, tmpl->mesh, pose);
  ExportSettings settings;
  settings.picture_height = 128;
  ExportStage stage(settings, *tmpl, pose, posed);
  const fs::path out = fs::path(::testing::TempDir()) / "export_stage_no_map";
  fs::remove_all(out);
  fs::create_directories(out);
  const StatusOr<ExportReport> report = stage.finish(out.string(), nullptr, nullptr);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->files, (std::vector<std::string>{"preview_fitted.png", "avatar.glb"}))
      << "no levels, heat map or map without a displacement image";
  EXPECT_FALSE(report->glb_has_displacement);
  EXPECT_LT(report->unpose_residual_m, 1e-12) << "inverse LBS of an exactly skinned mesh";
  EXPECT_TRUE(testing::passes_gltf_validator_without_warnings(out / "avatar.glb"));
  const json g = testing::glb_json_chunk(out / "avatar.glb");
  ASSERT_FALSE(g.is_discarded());
  EXPECT_FALSE(g.contains("extensionsUsed")) << "no map, no extension";
  const Image picture = read_picture(out / "preview_fitted.png");
  EXPECT_EQ(picture.width, 96);
  EXPECT_EQ(picture.height, 128);
  EXPECT_GT(testing::covered_fraction(picture, kWhite), 0.08) << "the subject is pictured";

  const StatusOr<AnimatableResult> rest =
      make_animatable_result(*tmpl, posed, pose, DisplacementImage{});
  ASSERT_TRUE(rest.ok()) << rest.status();
  double worst = 0;
  for (size_t i = 0; i < posed.positions.size(); ++i) {
    worst = std::max(worst, distance(rest->rest_control.positions[i], tmpl->mesh.positions[i]));
  }
  EXPECT_LT(worst, 1e-12) << "unposing the posed template gives the template (m)";
  TriangleMesh other = posed;
  other.faces.pop_back();
  EXPECT_EQ(make_animatable_result(*tmpl, other, pose, {}).status().code(),
            absl::StatusCode::kFailedPrecondition)
      << "a mesh of another topology";
}

// export.root_bone and export.t_pose: avatar.glb and the level files share one rig with the
// root bone, bound with the upper arms horizontal, valid without warnings (the Draco level
// decompressed too).
TEST(ExportStage, RootBoneAndTPoseRestInEveryFile) {
  const StatusOr<Template> tmpl = load_template("mannequin");
  ASSERT_TRUE(tmpl.ok()) << tmpl.status();
  ASSERT_TRUE(tmpl->mesh.has_uvs()) << "the built-in template carries its chart";
  const Pose pose = Pose::rest(tmpl->skeleton);
  ExportSettings settings;
  settings.pictures = false;
  settings.draco_max_level = 1;
  settings.normal_map_size = 64;
  settings.root_bone = true;
  settings.t_pose = true;
  ExportStage stage(settings, *tmpl, pose, tmpl->mesh);
  const fs::path out = fs::path(::testing::TempDir()) / "export_stage_t_pose";
  fs::remove_all(out);
  fs::create_directories(out);
  DisplacementImage map;
  map.width = map.height = 64;
  map.d_m.assign(64 * 64, 0.002f);
  const StatusOr<ExportReport> report = stage.finish(out.string(), &map, nullptr);
  ASSERT_TRUE(report.ok()) << report.status();
  for (const char* name : {"avatar.glb", "avatar_L1.glb", "avatar_L1.draco.glb"}) {
    EXPECT_TRUE(testing::passes_gltf_validator_decompressed(out / name)) << name;
    const json g = testing::glb_json_chunk(out / name);
    ASSERT_FALSE(g.is_discarded()) << name;
    EXPECT_EQ(g["nodes"][g["scenes"][0]["nodes"][0].get<int>()]["name"], kRootBoneName)
        << name << ": the root bone is the scene's root";
    EXPECT_EQ(g["skins"][0]["joints"].size(), size_t(kJointCount) + 1) << name;
    for (const int elbow : {kLElbow, kRElbow}) {
      // Rest rotations are identity: the elbow's translation is the upper arm in world axes.
      const json& arm = g["nodes"][elbow]["translation"];
      EXPECT_LT(std::abs(arm[1].get<double>()), 1e-6) << name << ": a horizontal upper arm";
      EXPECT_GT(std::abs(arm[0].get<double>()), 0.2) << name << ": along the side";
    }
  }
  PipelineSettings parsed;
  EXPECT_TRUE(
      apply_settings_json(R"({"export": {"root_bone": true, "t_pose": true}})", &parsed).ok());
  EXPECT_TRUE(parsed.export_settings.root_bone && parsed.export_settings.t_pose);
}

// export.walk_clip: avatar.glb and every level file (plain and Draco) carry the looping walk as
// their one glTF animation, every joint rotated and the hips translated, valid; off, none.
TEST(ExportStage, EveryGlbCarriesTheWalkClip) {
  const StatusOr<Template> tmpl = load_template("mannequin");
  ASSERT_TRUE(tmpl.ok()) << tmpl.status();
  const Pose pose = Pose::rest(tmpl->skeleton);  // the stage keeps a reference
  DisplacementImage map;
  map.width = map.height = 64;
  map.d_m.assign(64 * 64, 0.002f);
  for (const bool walk_clip : {true, false}) {
    ExportSettings settings;
    settings.pictures = false;
    settings.draco_max_level = 1;
    settings.normal_map_size = 64;
    settings.walk_clip = walk_clip;
    ExportStage stage(settings, *tmpl, pose, tmpl->mesh);
    const fs::path out = fs::path(::testing::TempDir()) / "export_stage_walk";
    fs::remove_all(out);
    fs::create_directories(out);
    DisplacementImage image = map;
    const StatusOr<ExportReport> report = stage.finish(out.string(), &image, nullptr);
    ASSERT_TRUE(report.ok()) << report.status();
    EXPECT_EQ(report->glb_walk_frames, walk_clip ? GaitCycleSettings().frames + 1 : 0);
    for (const char* name : {"avatar.glb", "avatar_L1.glb", "avatar_L1.draco.glb"}) {
      const json g = testing::glb_json_chunk(out / name);
      ASSERT_FALSE(g.is_discarded()) << name;
      if (!walk_clip) {
        EXPECT_FALSE(g.contains("animations")) << name;
        continue;
      }
      EXPECT_TRUE(testing::passes_gltf_validator_decompressed(out / name)) << name;
      ASSERT_EQ(g["animations"].size(), 1u) << name;
      const json& walk = g["animations"][0];
      EXPECT_EQ(walk["name"], "walk") << name;
      EXPECT_EQ(walk["channels"].size(), size_t(kJointCount) + 1) << name << ": rotations + hips";
      const json& times = g["accessors"][walk["samplers"][0]["input"].get<int>()];
      EXPECT_EQ(times["count"], GaitCycleSettings().frames + 1) << name;
      EXPECT_NEAR(times["max"][0].get<double>(), GaitCycleSettings().period_s, 1e-6) << name;
    }
  }
  PipelineSettings parsed;
  ASSERT_TRUE(apply_settings_json(R"({"export": {"walk_clip": false}})", &parsed).ok());
  EXPECT_FALSE(parsed.export_settings.walk_clip);
}

TEST(ExportStage, DisplacementPictureIsBoxFilteredWithZeroMidGrey) {
  DisplacementImage image;
  image.width = 1000;
  image.height = 600;
  image.d_m.assign(size_t(image.width) * image.height, 0.0f);
  std::vector<uint8_t> covered(image.d_m.size(), 0);
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width / 2; ++x) {  // left half: a ramp over +-4 mm, covered
      image.at(x, y) = float(0.004 * (2.0 * x / (image.width / 2 - 1) - 1.0));
      covered[size_t(y) * image.width + x] = 1;
    }
  }
  double range = 0;
  const Rgba8 bg{1, 2, 3, 255};
  const StatusOr<Image> picture = displacement_picture(image, &covered, 256, &range, bg);
  ASSERT_TRUE(picture.ok()) << picture.status();
  EXPECT_EQ(picture->width, 250) << "1000 / ceil(1000 / 256)";
  EXPECT_EQ(picture->height, 150);
  EXPECT_NEAR(range, 0.004, 1e-4) << "the 1st / 99th percentile of a symmetric ramp";
  EXPECT_EQ(picture->at(200, 70), bg) << "uncovered texels are background";
  const Rgba8 middle = picture->at(62, 70);  // texels 248..251 of 500: d about 0
  EXPECT_NEAR(middle.r, 128, 3) << "d = 0 is mid grey";
  EXPECT_LT(picture->at(0, 10).r, 10) << "-range is black";
  EXPECT_GT(picture->at(124, 10).r, 245) << "+range is white";
  EXPECT_FALSE(displacement_picture(DisplacementImage{}, nullptr, 256).ok()) << "an empty map";
  covered.pop_back();
  EXPECT_FALSE(displacement_picture(image, &covered, 256).ok()) << "a mask of another size";
}

TEST(ExportStage, SettingsAreValidatedAndOverridable) {
  PipelineSettings settings;
  EXPECT_TRUE(
      apply_settings_json(R"({"export": {"glb": false, "picture_height": 256}})", &settings).ok());
  EXPECT_FALSE(settings.export_settings.glb) << "export.glb override";
  EXPECT_EQ(settings.export_settings.picture_height, 256) << "export.picture_height override";
  EXPECT_EQ(apply_settings_json(R"({"export": {"picture_height": 8}})", &settings).code(),
            absl::StatusCode::kInvalidArgument)
      << "a picture too small to show anything";
  EXPECT_EQ(apply_settings_json(R"({"export": {"draco": true}})", &settings).code(),
            absl::StatusCode::kInvalidArgument)
      << "an unknown export setting";
  EXPECT_NE(settings_to_json(settings).find("\"picture_height\": 256"), std::string::npos)
      << "report.json records the export settings";
  EXPECT_TRUE(VerdictSettings{}.validate().ok()) << "the verdict's defaults are valid";
  EXPECT_TRUE(apply_settings_json(R"({"verdict": {"min_coverage_5mm": 0.9}})", &settings).ok());
  EXPECT_EQ(settings.verdict.min_coverage_5mm, 0.9) << "verdict.min_coverage_5mm override";
  const Status bad_verdict =
      apply_settings_json(R"({"verdict": {"min_coverage_1mm": 1.5}})", &settings);
  EXPECT_EQ(bad_verdict.code(), absl::StatusCode::kInvalidArgument) << "a share above 1";
  EXPECT_NE(std::string(bad_verdict.message()).find("min_coverage_1mm"), std::string::npos)
      << "the error names the setting: " << bad_verdict;
  const auto& stages = pipeline_stages();
  EXPECT_EQ(stages.back(), "export") << "export is the last stage";
  PipelineRequest request;
  request.out_dir = (fs::path(::testing::TempDir()) / "bad_stage").string();
  request.last_stage = "exprot";
  EXPECT_EQ(run_pipeline(request, {}).status().code(), absl::StatusCode::kInvalidArgument)
      << "an unknown --until stage";
}

}  // namespace
}  // namespace scanrig
