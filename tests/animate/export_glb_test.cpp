#include "animate/export_glb.h"

#include <draco/compression/decode.h>
#include <gtest/gtest.h>
#include <cstring>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

#include "animate/gltf_validator.h"
#include "animate/retarget.h"
#include "animate/test_pelt.h"
#include "map/image_io.h"
#include "mesh/measure.h"
#include "mesh/normals.h"
#include "model/mannequin.h"
#include "model/template_io.h"
#include "reconstruct/reconstruct.h"
#include "support/test_data.h"

namespace scanrig {
namespace {

namespace fs = std::filesystem;

DisplacementImage ripple_map(int size) {
  DisplacementImage im;
  im.width = im.height = size;
  im.d_m.resize(size_t(size) * size);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      im.at(x, y) = float(0.004 * std::sin(0.2 * x) * std::cos(0.15 * y) - 0.001);
    }
  return im;
}

using testing::passes_gltf_validator;

Template mannequin_with_chart() {
  Template t = make_mannequin();
  if (!t.mesh.has_uvs()) {
    const Status s = testing::add_humanoid_pelt(&t.mesh);
    EXPECT_TRUE(s.ok()) << s;
  }
  return t;
}

std::vector<Pose> some_poses(const Skeleton& s) {
  std::vector<Pose> poses;
  for (int f = 0; f < 10; ++f) {
    Pose p = Pose::rest(s);
    p.dofs[s.dof_offset(kLElbow)] = 0.1 * f;
    p.dofs[s.dof_offset(kRShoulder)] = 0.05 * f;
    p.root_translation = {0, 0, 0.02 * f};
    poses.push_back(p);
  }
  return poses;
}

TEST(ExportGlb, MannequinWithDisplacementAndAnimationIsValidGltf) {
  const Template t = mannequin_with_chart();
  const DisplacementImage map = ripple_map(128);
  GlbAnimation anim;
  anim.poses = some_poses(t.skeleton);
  const fs::path out = fs::path(::testing::TempDir()) / "mannequin_rigged.glb";
  const Status s = export_rigged_glb(t.mesh, t.skeleton, &map, &anim, out.string());
  ASSERT_TRUE(s.ok()) << s;
  EXPECT_TRUE(passes_gltf_validator(out));

  // The extension is there, used but not required, and carries the quantisation. Read from
  // the glb's JSON chunk directly.
  const nlohmann::json g = testing::glb_json_chunk(out);
  ASSERT_FALSE(g.is_discarded()) << "a glb with a JSON chunk";
  ASSERT_EQ(g["materials"].size(), 1u);
  const nlohmann::json& ext = g["materials"][0]["extensions"][kDisplacementExtension];
  ASSERT_TRUE(ext.is_object()) << "material extension";
  DisplacementImage q = map;
  quantise(q);
  EXPECT_NEAR(ext["offset"].get<double>(), q.offset_m, 1e-12) << "offset";
  EXPECT_NEAR(ext["scale"].get<double>(), q.scale_m * 65535, 1e-9) << "scale";
  EXPECT_EQ(ext["texture"]["index"].get<int>(), 0) << "texture index";
  EXPECT_EQ(g["extensionsUsed"], nlohmann::json::array({kDisplacementExtension}));
  EXPECT_FALSE(g.contains("extensionsRequired")) << "loaders ignoring it must still load it";
  ASSERT_EQ(g["animations"].size(), 1u);
  EXPECT_EQ(g["animations"][0]["channels"].size(), size_t(kJointCount) + 1)
      << "a rotation per joint and the root translation";
  ASSERT_EQ(g["images"].size(), 1u);
  EXPECT_GE(g["images"][0]["bufferView"].get<int>(), 0) << "the PNG is in the binary chunk";

  // The skin and mesh are checked by the validator above; read_rigged_glb's in-process
  // tinygltf file read is not used here (see the report: "FS callback not set" in this binary).
}

TEST(ExportGlb, RetargetedWalkOnBothTemplatesIsValidGltf) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  const auto clip = read_bvh((data / "mocap" / "makehuman_walk1.bvh").string());
  ASSERT_TRUE(clip.ok()) << clip.status();
  std::vector<Template> templates = {mannequin_with_chart()};
  auto mh = load_template("makehuman", (data / "base_model").string());
  ASSERT_TRUE(mh.ok()) << mh.status();
  templates.push_back(*mh);
  for (const Template& t : templates) {
    const auto motion = retarget(*clip, t.skeleton);
    ASSERT_TRUE(motion.ok()) << t.name << ": " << motion.status();
    GlbAnimation anim{"walk1", motion->report.frame_time_s, motion->poses};
    const DisplacementImage map = ripple_map(256);
    const fs::path out = fs::path(::testing::TempDir()) / (t.name + "_walk.glb");
    const Status s = export_rigged_glb(t.mesh, t.skeleton, &map, &anim, out.string());
    ASSERT_TRUE(s.ok()) << t.name << ": " << s;
    EXPECT_TRUE(passes_gltf_validator(out)) << t.name;
  }
}

TEST(ExportGlb, EmbedsAnExistingDisplacementPngAndChecksItsSize) {
  const Template t = mannequin_with_chart();
  const DisplacementImage map = ripple_map(96);
  const fs::path dir = fs::path(::testing::TempDir());
  const fs::path png = dir / "existing_displacement.png";
  ASSERT_TRUE(write_displacement_image(png.string(), map).ok());
  std::ifstream in(png, std::ios::binary);
  const std::string png_bytes((std::istreambuf_iterator<char>(in)),
                              std::istreambuf_iterator<char>());
  GlbExportSettings settings;
  settings.displacement_png_path = png.string();
  const fs::path out = dir / "existing_png.glb";
  const Status s = export_rigged_glb(t.mesh, t.skeleton, &map, nullptr, out.string(), settings);
  ASSERT_TRUE(s.ok()) << s;
  EXPECT_TRUE(passes_gltf_validator(out));
  const nlohmann::json g = testing::glb_json_chunk(out);
  ASSERT_FALSE(g.is_discarded());
  ASSERT_EQ(g["images"].size(), 1u);
  const int view = g["images"][0]["bufferView"].get<int>();
  EXPECT_EQ(g["bufferViews"][view]["byteLength"].get<size_t>(), png_bytes.size())
      << "the given PNG is embedded byte for byte";

  const DisplacementImage other = ripple_map(64);
  EXPECT_EQ(export_rigged_glb(t.mesh, t.skeleton, &other, nullptr, out.string(), settings).code(),
            absl::StatusCode::kInvalidArgument)
      << "a PNG of another size than the image";
  settings.displacement_png_path = (dir / "existing_png.glb").string();
  EXPECT_EQ(export_rigged_glb(t.mesh, t.skeleton, &map, nullptr, out.string(), settings).code(),
            absl::StatusCode::kInvalidArgument)
      << "a file that is not a PNG";
}

TEST(ExportGlb, DracoLevelsAreValidAndDecodeToTheSkinnedLevel) {
  const Template t = mannequin_with_chart();
  const DisplacementImage map = ripple_map(128);
  auto rec = reconstruct_level(t.mesh, map, 1);
  ASSERT_TRUE(rec.ok()) << rec.status();
  auto skin = level_skin(t.mesh, rec->binding);
  ASSERT_TRUE(skin.ok()) << skin.status();
  TriangleMesh level = rec->mesh;
  level.skin = *skin;
  compute_vertex_normals(level);
  // Blended weights sum to 1, and a vertex on a control corner has that corner's skin.
  int corners = 0;
  for (size_t i = 0; i < level.skin.size(); ++i) {
    double sum = 0;
    for (double w : level.skin[i].weight) sum += w;
    ASSERT_NEAR(sum, 1.0, 1e-12) << "vertex " << i << "'s weights";
    const NormalVolumeCoordinates& c = rec->binding[i];
    if (std::abs(c.a - 1.0) > 1e-12) continue;
    ++corners;
    const SkinInfluences& want = t.mesh.skin[t.mesh.faces[c.face][0]];
    for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
      if (want.weight[k] == 0) continue;
      double got = 0;
      for (int m = 0; m < SkinInfluences::kMaxInfluences; ++m) {
        if (level.skin[i].bone[m] == want.bone[k]) got += level.skin[i].weight[m];
      }
      EXPECT_NEAR(got, want.weight[k], 1e-9) << "corner vertex " << i << ", bone " << want.bone[k];
    }
  }
  EXPECT_GT(corners, 100) << "level 1 keeps the control vertices";

  const fs::path out = fs::path(::testing::TempDir()) / "draco_levels.glb";
  const Status s = export_draco_levels_glb(t.mesh, t.skeleton, {{"level_1", &level}}, out.string());
  ASSERT_TRUE(s.ok()) << s;
  EXPECT_TRUE(passes_gltf_validator(out));
  const nlohmann::json g = testing::glb_json_chunk(out);
  ASSERT_FALSE(g.is_discarded());
  EXPECT_EQ(g["extensionsRequired"], nlohmann::json::array({kDracoExtension}))
      << "the Draco primitive has no fallback";
  ASSERT_EQ(g["meshes"].size(), 2u) << "the control mesh and one level";
  EXPECT_EQ(g["nodes"].back()["skin"].get<int>(), 0) << "the level is skinned to the rig";
  const nlohmann::json& prim = g["meshes"][1]["primitives"][0];
  const nlohmann::json& ext = prim["extensions"][kDracoExtension];
  const nlohmann::json& view = g["bufferViews"][ext["bufferView"].get<int>()];
  const std::string bin = testing::glb_binary_chunk(out);
  ASSERT_GE(bin.size(), view["byteOffset"].get<size_t>() + view["byteLength"].get<size_t>());
  draco::DecoderBuffer buffer;
  buffer.Init(bin.data() + view["byteOffset"].get<size_t>(), view["byteLength"].get<size_t>());
  draco::Decoder decoder;
  auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
  ASSERT_TRUE(decoded.ok()) << decoded.status().error_msg();
  const draco::Mesh& dm = *decoded.value();
  EXPECT_EQ(int64_t(dm.num_points()), level.vertex_count()) << "one Draco point per vertex";
  EXPECT_EQ(int64_t(dm.num_faces()), level.face_count());
  EXPECT_EQ(g["accessors"][prim["attributes"]["POSITION"].get<int>()]["count"].get<int64_t>(),
            int64_t(dm.num_points()))
      << "the accessor counts the decoded points";
  const auto* pos = dm.GetAttributeByUniqueId(ext["attributes"]["POSITION"].get<uint32_t>());
  const auto* joints = dm.GetAttributeByUniqueId(ext["attributes"]["JOINTS_0"].get<uint32_t>());
  const auto* weights = dm.GetAttributeByUniqueId(ext["attributes"]["WEIGHTS_0"].get<uint32_t>());
  ASSERT_TRUE(pos && joints && weights) << "the extension names the Draco attributes";
  // Edgebreaker renumbers points: match each to the nearest level vertex (brute force, 5k).
  const double step = compute_bounds(level).size().y / (1 << 14);
  double worst = 0;
  int weight_mismatches = 0;
  for (uint32_t p = 0; p < dm.num_points(); ++p) {
    float x[3];
    uint8_t j[4], w[4];
    pos->GetMappedValue(draco::PointIndex(p), x);
    joints->GetMappedValue(draco::PointIndex(p), j);
    weights->GetMappedValue(draco::PointIndex(p), w);
    int best = 0;
    double best_d = 1e300;
    for (int v = 0; v < level.vertex_count(); ++v) {
      const double d = squared_norm(level.positions[v] - Vec3{x[0], x[1], x[2]});
      if (d < best_d) best_d = d, best = v;
    }
    worst = std::max(worst, std::sqrt(best_d));
    EXPECT_EQ(w[0] + w[1] + w[2] + w[3], 255) << "8-bit weights sum to one";
    for (int k = 0; k < 4; ++k) {
      const SkinInfluences& want = level.skin[best];
      if (want.weight[k] == 0) continue;
      double got = 0;
      for (int m = 0; m < 4; ++m) got += j[m] == want.bone[k] ? w[m] / 255.0 : 0.0;
      weight_mismatches += std::abs(got - want.weight[k]) > 1.5 / 255;
    }
  }
  EXPECT_LT(worst, 2 * step) << "positions within the 14-bit quantisation (m)";
  EXPECT_EQ(weight_mismatches, 0) << "joints and weights survive compression";

  TriangleMesh no_skin = level;
  no_skin.skin.clear();
  EXPECT_EQ(export_draco_levels_glb(t.mesh, t.skeleton, {{"bad", &no_skin}}, out.string()).code(),
            absl::StatusCode::kInvalidArgument)
      << "a level without skin";
}

TEST(ExportGlb, RejectsAMeshWithoutSkinAndBadAnimations) {
  const Template t = mannequin_with_chart();
  const fs::path out = fs::path(::testing::TempDir()) / "bad.glb";
  TriangleMesh no_skin = t.mesh;
  no_skin.skin.clear();
  EXPECT_EQ(export_rigged_glb(no_skin, t.skeleton, nullptr, nullptr, out.string()).code(),
            absl::StatusCode::kFailedPrecondition)
      << "a result without a skin";
  GlbAnimation anim;
  anim.poses = some_poses(t.skeleton);
  anim.poses[3].dofs.pop_back();
  EXPECT_FALSE(export_rigged_glb(t.mesh, t.skeleton, nullptr, &anim, out.string()).ok())
      << "a frame with the wrong DOF count";
  anim.poses = some_poses(t.skeleton);
  anim.frame_time_s = 0;
  EXPECT_FALSE(export_rigged_glb(t.mesh, t.skeleton, nullptr, &anim, out.string()).ok())
      << "zero frame time";
  DisplacementImage empty;
  EXPECT_FALSE(export_rigged_glb(t.mesh, t.skeleton, &empty, nullptr, out.string()).ok())
      << "an empty displacement image";
}

}  // namespace
}  // namespace scanrig
