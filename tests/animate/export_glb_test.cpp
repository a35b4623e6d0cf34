#include "animate/export_glb.h"

#include <draco/compression/decode.h>
#include <gtest/gtest.h>
#include <cstring>
#include <nlohmann/json.hpp>

#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <set>
#include <sstream>
#include <tuple>

#include "animate/export_fixtures.h"
#include "animate/gltf_clients.h"
#include "animate/gltf_validator.h"
#include "animate/retarget.h"
#include "animate/standard_gltf.h"
#include "animate/t_pose.h"
#include "animate/test_pelt.h"
#include "core/file_io.h"
#include "map/image_io.h"
#include "mesh/measure.h"
#include "mesh/normals.h"
#include "model/kinematics.h"
#include "model/mannequin.h"
#include "model/template_io.h"
#include "reconstruct/reconstruct.h"
#include "support/test_data.h"

namespace scanrig {
namespace {

namespace fs = std::filesystem;

using testing::mannequin_with_chart;
using testing::passes_gltf_validator_without_warnings;
using testing::ripple_map;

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
  EXPECT_TRUE(passes_gltf_validator_without_warnings(out));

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
  ASSERT_EQ(g["images"].size(), 2u) << "the displacement and the normal map";
  EXPECT_GE(g["images"][0]["bufferView"].get<int>(), 0) << "the PNG is in the binary chunk";
  EXPECT_EQ(g["materials"][0]["normalTexture"]["index"].get<int>(), 1) << "the baked normal map";
  EXPECT_TRUE(g["meshes"][0]["primitives"][0]["attributes"].contains("TANGENT"));

  // The skin and mesh are checked by the validator above; read_rigged_glb's in-process
  // tinygltf file read is not used here (see the report: "FS callback not set" in this binary).
}

// Every joint node names its bone in Mixamo, Unity Humanoid and VRM 1.0 (node extras), each
// scheme's required bones are there once, and the names mean what they say in glTF's frame: the
// avatar faces +Z (its toes point there) and the "left" bones are on its left, +X.
TEST(ExportGlb, EveryJointNodeCarriesItsHumanoidNamesAndTheAvatarFacesPlusZ) {
  const Template t = mannequin_with_chart();
  const fs::path out = fs::path(::testing::TempDir()) / "humanoid_names.glb";
  GlbExportSettings gs;
  gs.root_bone = true;
  const Status s = export_rigged_glb(t.mesh, t.skeleton, nullptr, nullptr, out.string(), gs);
  ASSERT_TRUE(s.ok()) << s;
  const nlohmann::json g = testing::glb_json_chunk(out);
  ASSERT_FALSE(g.is_discarded());
  const nlohmann::json& nodes = g["nodes"];
  std::vector<int> parent(nodes.size(), -1);
  for (size_t n = 0; n < nodes.size(); ++n)
    for (const auto& c : nodes[n].value("children", nlohmann::json::array())) parent[c] = int(n);
  // World positions from the translations (the rest rotations are identity: see the T-pose test).
  auto world = [&](int n) {
    Vec3 p{};
    for (; n >= 0; n = parent[n]) {
      const nlohmann::json& tr = nodes[n].value("translation", nlohmann::json::array({0, 0, 0}));
      p += Vec3{tr[0].get<double>(), tr[1].get<double>(), tr[2].get<double>()};
    }
    return p;
  };
  std::map<std::string, int> vrm;  // VRM name -> skin joint index
  std::set<std::string> mixamo, unity;
  const nlohmann::json& joints = g["skins"][0]["joints"];
  for (size_t i = 0; i < joints.size(); ++i) {
    const nlohmann::json& node = nodes[joints[i].get<int>()];
    if (node["name"] == kRootBoneName) {
      EXPECT_FALSE(node.contains("extras")) << "the root bone is no humanoid bone";
      continue;
    }
    ASSERT_TRUE(node.contains("extras") && node["extras"].contains("humanoid")) << node["name"];
    const nlohmann::json& h = node["extras"]["humanoid"];
    const std::string m = h["mixamo"], u = h["unity"], v = h["vrm"];
    EXPECT_EQ(m.rfind("mixamorig:", 0), 0u) << m;
    EXPECT_TRUE(mixamo.insert(m).second) << m << " twice";
    EXPECT_TRUE(unity.insert(u).second) << u << " twice";
    EXPECT_TRUE(vrm.emplace(v, int(i)).second) << v << " twice";
    EXPECT_EQ(v, std::string(1, char(std::tolower(u[0]))) + u.substr(1))
        << "Unity's HumanBodyBones and VRM's humanBones name the same bone";
  }
  EXPECT_EQ(vrm.size(), size_t(kJointCount));
  // The bones Unity's Humanoid avatar and VRM 1.0 require (the spine, head and limbs).
  for (const char* b : {"hips", "spine", "head", "leftUpperArm", "leftLowerArm", "leftHand",
                        "rightUpperArm", "rightLowerArm", "rightHand", "leftUpperLeg",
                        "leftLowerLeg", "leftFoot", "rightUpperLeg", "rightLowerLeg", "rightFoot"})
    EXPECT_TRUE(vrm.count(b)) << b << " is required";
  ASSERT_TRUE(vrm.count("hips") && vrm.count("leftFoot") && vrm.count("head"));

  const auto node_of = [&](const std::string& name) { return joints[vrm[name]].get<int>(); };
  const Vec3 hips = world(node_of("hips"));
  for (const auto& [name, joint] : vrm) {
    const double x = world(joints[joint].get<int>()).x - hips.x;
    if (name.rfind("left", 0) == 0) {
      EXPECT_GT(x, 0.01) << name << " on the avatar's left (+X)";
    } else if (name.rfind("right", 0) == 0) {
      EXPECT_LT(x, -0.01) << name << " on the avatar's right";
    }
  }
  EXPECT_GT(world(node_of("head")).y, hips.y + 0.3) << "+Y up";
  // The toes: the left foot's vertices lie ahead of its ankle, along +Z.
  const auto read = testing::read_standard_primitive(out);
  ASSERT_TRUE(read.ok()) << read.status();
  const Vec3 ankle = world(node_of("leftFoot"));
  Vec3 ahead{};
  int count = 0;
  for (size_t v = 0; v < read->mesh.skin.size(); ++v)
    for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k)
      if (read->mesh.skin[v].bone[k] == vrm["leftFoot"] && read->mesh.skin[v].weight[k] >= 0.5) {
        ahead += read->mesh.positions[v] - ankle;
        ++count;
      }
  ASSERT_GT(count, 0) << "vertices on the left foot";
  ahead = ahead / count;
  EXPECT_GT(ahead.z, 0.02) << "the foot reaches forward of the ankle: the avatar faces +Z";
  EXPECT_GT(ahead.z, 3 * std::abs(ahead.x)) << "facing +Z, not turned";
}

// The float values of accessor `index` of a glb (tightly packed, as the export writes them).
std::vector<float> accessor_floats(const nlohmann::json& g, const std::string& bin, int index) {
  const nlohmann::json& a = g["accessors"][index];
  const nlohmann::json& view = g["bufferViews"][a["bufferView"].get<int>()];
  const std::string type = a["type"];
  const int n = type == "SCALAR" ? 1 : type == "VEC3" ? 3 : type == "VEC4" ? 4 : 16;
  std::vector<float> out(size_t(n) * a["count"].get<size_t>());
  std::memcpy(out.data(), bin.data() + view.value("byteOffset", 0) + a.value("byteOffset", 0),
              out.size() * sizeof(float));
  return out;
}

// The keys of `path` ("rotation", "translation") of `node` in animation 0, empty if none.
std::vector<float> channel_keys(const nlohmann::json& g, const std::string& bin, int node,
                                const char* path) {
  const nlohmann::json& anim = g["animations"][0];
  for (const auto& c : anim["channels"]) {
    if (c["target"]["node"] != node || c["target"]["path"] != path) continue;
    return accessor_floats(g, bin, anim["samplers"][c["sampler"].get<int>()]["output"]);
  }
  return {};
}

TEST(ExportGlb, RootBoneStandsOnTheFloorUnderTheHipsInEveryFrame) {
  const Template t = mannequin_with_chart();
  GlbAnimation anim;
  anim.poses = some_poses(t.skeleton);
  for (size_t f = 0; f < anim.poses.size(); ++f) {  // travel in x and z, bob up and down
    anim.poses[f].root_translation = {0.03 * f, 0.01 * std::sin(double(f)), 0.05 * f};
  }
  const fs::path dir = fs::path(::testing::TempDir());
  GlbExportSettings gs;
  gs.normal_map = false;
  const fs::path plain = dir / "no_root_bone.glb", rooted = dir / "root_bone.glb";
  ASSERT_TRUE(export_rigged_glb(t.mesh, t.skeleton, nullptr, &anim, plain.string(), gs).ok());
  gs.root_bone = true;
  const Status s = export_rigged_glb(t.mesh, t.skeleton, nullptr, &anim, rooted.string(), gs);
  ASSERT_TRUE(s.ok()) << s;
  EXPECT_TRUE(passes_gltf_validator_without_warnings(rooted));

  const nlohmann::json g = testing::glb_json_chunk(rooted);
  const std::string bin = testing::glb_binary_chunk(rooted);
  ASSERT_FALSE(g.is_discarded());
  int root = -1;
  for (size_t n = 0; n < g["nodes"].size(); ++n)
    if (g["nodes"][n]["name"] == kRootBoneName) root = int(n);
  ASSERT_GE(root, 0) << "a node named root";
  EXPECT_EQ(g["nodes"][root]["children"], nlohmann::json::array({kRoot})) << "above the hips";
  EXPECT_EQ(g["scenes"][0]["nodes"][0], root) << "the scene's root";
  EXPECT_EQ(g["skins"][0]["joints"].back(), root) << "a joint of the skin";
  EXPECT_EQ(g["skins"][0]["skeleton"], root);
  EXPECT_EQ(g["skins"][0]["joints"].size(), size_t(kJointCount) + 1);

  double floor = 1e9;
  for (const Vec3& p : t.mesh.positions) floor = std::min(floor, p.y);
  const std::vector<float> on_floor = channel_keys(g, bin, root, "translation");
  const std::vector<float> hips_local = channel_keys(g, bin, kRoot, "translation");
  const nlohmann::json g0 = testing::glb_json_chunk(plain);
  const std::vector<float> hips_without =
      channel_keys(g0, testing::glb_binary_chunk(plain), kRoot, "translation");
  ASSERT_EQ(on_floor.size(), 3 * anim.poses.size());
  ASSERT_EQ(hips_local.size(), on_floor.size());
  ASSERT_EQ(hips_without.size(), on_floor.size());
  double worst_floor = 0, worst_under = 0, worst_same = 0;
  for (size_t f = 0; f < anim.poses.size(); ++f) {
    const float* r = &on_floor[3 * f];
    const float* h = &hips_local[3 * f];
    const float* w = &hips_without[3 * f];
    worst_floor = std::max(worst_floor, std::abs(r[1] - floor));
    // The hips' world position is the root's plus their local translation (the root does not
    // rotate): straight above it, and where the file without a root bone puts them.
    worst_under = std::max({worst_under, std::abs(double(h[0])), std::abs(double(h[2]))});
    for (int k = 0; k < 3; ++k)
      worst_same = std::max(worst_same, std::abs(double(r[k] + h[k] - w[k])));
  }
  std::printf(
      "root bone over %zu frames: |y - floor| <= %.2g m, hips off the vertical <= %.2g m, "
      "hips moved <= %.2g m\n",
      anim.poses.size(), worst_floor, worst_under, worst_same);
  EXPECT_LT(worst_floor, 1e-6) << "the root bone is on the floor in every frame";
  EXPECT_LT(worst_under, 1e-6) << "the root bone is under the hips in every frame";
  EXPECT_LT(worst_same, 1e-5) << "the hips move as without the root bone";
  EXPECT_GT(on_floor[3 * (anim.poses.size() - 1) + 2] - on_floor[2], 0.4)
      << "the root bone carries the travel";

  const std::string missing = testing::expect_clients_load({rooted});
  if (!missing.empty()) GTEST_SKIP() << "glTF clients not run: " << missing;
}

Mat3 quaternion_matrix(double x, double y, double z, double w) {
  Mat3 m;
  m(0, 0) = 1 - 2 * (y * y + z * z), m(0, 1) = 2 * (x * y - z * w), m(0, 2) = 2 * (x * z + y * w);
  m(1, 0) = 2 * (x * y + z * w), m(1, 1) = 1 - 2 * (x * x + z * z), m(1, 2) = 2 * (y * z - x * w);
  m(2, 0) = 2 * (x * z - y * w), m(2, 1) = 2 * (y * z + x * w), m(2, 2) = 1 - 2 * (x * x + y * y);
  return m;
}

// World positions of the 17 joint nodes at animation frame `f` (nodes 0..16, parents first),
// from the nodes' rest TRS and the animation's keys, as a glTF client evaluates them.
std::array<Vec3, kJointCount> joint_positions(const nlohmann::json& g, const std::string& bin,
                                              int f) {
  std::array<Transform, kJointCount> world;
  std::array<Vec3, kJointCount> out;
  for (int j = 0; j < kJointCount; ++j) {
    const nlohmann::json& node = g["nodes"][j];
    Vec3 t{0, 0, 0};
    if (node.contains("translation"))
      t = {node["translation"][0], node["translation"][1], node["translation"][2]};
    Mat3 r;
    const std::vector<float> tk = channel_keys(g, bin, j, "translation");
    if (!tk.empty()) t = {tk[3 * f], tk[3 * f + 1], tk[3 * f + 2]};
    const std::vector<float> rk = channel_keys(g, bin, j, "rotation");
    if (!rk.empty()) r = quaternion_matrix(rk[4 * f], rk[4 * f + 1], rk[4 * f + 2], rk[4 * f + 3]);
    const Transform local{r, t};
    const int parent = humanoid_parent(j);
    world[j] = parent < 0 ? local : world[parent] * local;
    out[j] = world[j].translation;
  }
  return out;
}

TEST(ExportGlb, TPoseRestPosesEveryJointWhereTheAPoseRestDoes) {
  const Template t = mannequin_with_chart();
  const auto tp = t_pose_rest(t.mesh, t.skeleton);
  ASSERT_TRUE(tp.ok()) << tp.status();
  for (const auto& [shoulder, elbow, side] :
       {std::tuple{kLShoulder, kLElbow, 1.0}, std::tuple{kRShoulder, kRElbow, -1.0}}) {
    const Vec3 arm =
        tp->skeleton.joints[elbow].rest_position - tp->skeleton.joints[shoulder].rest_position;
    EXPECT_LT(std::abs(arm.y), 1e-9) << "the upper arm is horizontal";
    EXPECT_LT(std::abs(arm.z), 1e-9) << "and along the side";
    EXPECT_GT(side * arm.x, 0.2) << "pointing outwards";
  }
  std::printf("T-pose rest: forearms at most %.1f deg off the horizontal\n",
              tp->max_forearm_tilt_rad * 180 / M_PI);
  EXPECT_EQ(tp->control.vertex_count(), t.mesh.vertex_count());

  GlbAnimation anim;
  anim.poses = some_poses(t.skeleton);
  const fs::path dir = fs::path(::testing::TempDir());
  const fs::path a_file = dir / "a_pose_rest.glb", t_file = dir / "t_pose_rest.glb";
  GlbExportSettings gs;
  gs.normal_map = false;
  ASSERT_TRUE(export_rigged_glb(t.mesh, t.skeleton, nullptr, &anim, a_file.string(), gs).ok());
  gs.rest_rotations = &tp->rotation;
  const Status s =
      export_rigged_glb(tp->control, tp->skeleton, nullptr, &anim, t_file.string(), gs);
  ASSERT_TRUE(s.ok()) << s;
  EXPECT_TRUE(passes_gltf_validator_without_warnings(t_file));
  const nlohmann::json ga = testing::glb_json_chunk(a_file), gt = testing::glb_json_chunk(t_file);
  const std::string ba = testing::glb_binary_chunk(a_file), bt = testing::glb_binary_chunk(t_file);
  double worst = 0, worst_fk = 0;
  for (size_t f = 0; f < anim.poses.size(); ++f) {
    const auto pa = joint_positions(ga, ba, int(f)), pt = joint_positions(gt, bt, int(f));
    const SkeletonState fk = forward_kinematics(t.skeleton, anim.poses[f]);
    for (int j = 0; j < kJointCount; ++j) {
      worst = std::max(worst, distance(pa[j], pt[j]));
      worst_fk = std::max(worst_fk, distance(pa[j], fk.joint_world[j].translation));
    }
  }
  std::printf(
      "joints of the T-pose file vs the A-pose file over %zu frames: <= %.2g m "
      "(A-pose file vs the skeleton's kinematics: <= %.2g m)\n",
      anim.poses.size(), worst, worst_fk);
  EXPECT_LT(worst_fk, 1e-5) << "the evaluator reads the A-pose file as the skeleton poses it";
  EXPECT_LT(worst, 1e-5) << "the T-pose file poses every joint where the A-pose file does";

  const std::string missing = testing::expect_clients_load({t_file});
  if (!missing.empty()) GTEST_SKIP() << "glTF clients not run: " << missing;
}

TEST(ExportGlb, RetargetedWalkOnBothTemplatesIsValidGltf) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  const auto clip = read_bvh((data / "mocap" / "makehuman_walk1.bvh").string());
  ASSERT_TRUE(clip.ok()) << clip.status();
  std::vector<Template> templates = {mannequin_with_chart()};
  auto mh = load_template("makehuman", (data / "base_model").string());
  ASSERT_TRUE(mh.ok()) << mh.status();
  templates.push_back(*mh);
  std::vector<fs::path> walks;
  for (const Template& t : templates) {
    const auto motion = retarget(*clip, t.skeleton);
    ASSERT_TRUE(motion.ok()) << t.name << ": " << motion.status();
    GlbAnimation anim{"walk1", motion->report.frame_time_s, motion->poses};
    const DisplacementImage map = ripple_map(256);
    const fs::path out = fs::path(::testing::TempDir()) / (t.name + "_walk.glb");
    const Status s = export_rigged_glb(t.mesh, t.skeleton, &map, &anim, out.string());
    ASSERT_TRUE(s.ok()) << t.name << ": " << s;
    EXPECT_TRUE(passes_gltf_validator_without_warnings(out)) << t.name;
    walks.push_back(out);
  }
  // The walk plays in three.js with every track bound to a bone; assimp reads its channels.
  const std::string missing = testing::expect_clients_load(walks);
  if (!missing.empty()) GTEST_SKIP() << "glTF clients not run: " << missing;
}

TEST(GltfClients, RefuseATruncatedFile) {
  // The client checks can fail: the first 20 kB of a valid glb is read by neither.
  const Template t = mannequin_with_chart();
  const fs::path dir = fs::path(::testing::TempDir());
  const fs::path whole = dir / "clients_whole.glb", cut = dir / "clients_truncated.glb";
  ASSERT_TRUE(export_rigged_glb(t.mesh, t.skeleton, nullptr, nullptr, whole.string()).ok());
  const std::string bytes = read_file(whole.string()).value_or("");
  ASSERT_GT(bytes.size(), 20000u);
  ASSERT_TRUE(write_file(cut.string(), bytes.substr(0, 20000)).ok());
  const std::string no_assimp = testing::assimp_missing();
  if (no_assimp.empty()) {
    testing::AssimpInfo info;
    EXPECT_TRUE(testing::assimp_reads_as_written(whole));
    EXPECT_FALSE(testing::read_by_assimp(cut, &info)) << "assimp reads a truncated file";
  }
  const std::string no_threejs = testing::threejs_missing();
  if (no_threejs.empty()) {
    EXPECT_TRUE(testing::loads_in_threejs({whole}));
    EXPECT_FALSE(testing::loads_in_threejs({whole, cut})) << "three.js loads a truncated file";
  }
  if (!no_assimp.empty() || !no_threejs.empty())
    GTEST_SKIP() << "glTF clients not run: " << no_assimp << " " << no_threejs;
}

TEST(ExportGlb, EmbedsAGivenDisplacementPngAndChecksItsSize) {
  const Template t = mannequin_with_chart();
  const DisplacementImage map = ripple_map(96);
  const fs::path dir = fs::path(::testing::TempDir());
  const fs::path png = dir / "existing_displacement.png";
  ASSERT_TRUE(write_displacement_image(png.string(), map).ok());
  const std::string file = read_file(png.string()).value_or("");
  const std::vector<unsigned char> png_bytes(file.begin(), file.end());
  const StatusOr<std::vector<uint8_t>> encoded = encode_displacement_png(map);
  ASSERT_TRUE(encoded.ok()) << encoded.status();
  EXPECT_TRUE(*encoded == png_bytes) << "encoded in memory, the bytes of the file";
  GlbExportSettings settings;
  settings.displacement_png = &png_bytes;
  const fs::path out = dir / "existing_png.glb";
  const Status s = export_rigged_glb(t.mesh, t.skeleton, &map, nullptr, out.string(), settings);
  ASSERT_TRUE(s.ok()) << s;
  EXPECT_TRUE(passes_gltf_validator_without_warnings(out));
  const nlohmann::json g = testing::glb_json_chunk(out);
  ASSERT_FALSE(g.is_discarded());
  ASSERT_EQ(g["images"].size(), 2u);
  const int view = g["images"][0]["bufferView"].get<int>();
  EXPECT_EQ(g["bufferViews"][view]["byteLength"].get<size_t>(), png_bytes.size())
      << "the given PNG is embedded byte for byte";

  const DisplacementImage other = ripple_map(64);
  EXPECT_EQ(export_rigged_glb(t.mesh, t.skeleton, &other, nullptr, out.string(), settings).code(),
            absl::StatusCode::kInvalidArgument)
      << "a PNG of another size than the image";
  const std::vector<unsigned char> not_png(png_bytes.begin() + 1, png_bytes.end());
  settings.displacement_png = &not_png;
  EXPECT_EQ(export_rigged_glb(t.mesh, t.skeleton, &map, nullptr, out.string(), settings).code(),
            absl::StatusCode::kInvalidArgument)
      << "bytes that are not a PNG";
}

TEST(ExportGlb, LevelSkinBlendsTheControlCornersWeights) {
  const Template t = mannequin_with_chart();
  const DisplacementImage map = ripple_map(128);
  auto rec = reconstruct_level(t.mesh, map, 1);
  ASSERT_TRUE(rec.ok()) << rec.status();
  auto skin = level_skin(t.mesh, rec->binding);
  ASSERT_TRUE(skin.ok()) << skin.status();
  // Blended weights sum to 1, and a vertex on a control corner has that corner's skin.
  int corners = 0;
  for (size_t i = 0; i < skin->size(); ++i) {
    double sum = 0;
    for (double w : (*skin)[i].weight) sum += w;
    ASSERT_NEAR(sum, 1.0, 1e-12) << "vertex " << i << "'s weights";
    const NormalVolumeCoordinates& c = rec->binding[i];
    if (std::abs(c.a - 1.0) > 1e-12) continue;
    ++corners;
    const SkinInfluences& want = t.mesh.skin[t.mesh.faces[c.face][0]];
    for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
      if (want.weight[k] == 0) continue;
      double got = 0;
      for (int m = 0; m < SkinInfluences::kMaxInfluences; ++m) {
        if ((*skin)[i].bone[m] == want.bone[k]) got += (*skin)[i].weight[m];
      }
      EXPECT_NEAR(got, want.weight[k], 1e-9) << "corner vertex " << i << ", bone " << want.bone[k];
    }
  }
  EXPECT_GT(corners, 100) << "level 1 keeps the control vertices";
}

// The residual layer rides along as one more primitive of the skinned mesh: its own untextured
// material, its skin as the layer has it, in avatar.glb and in both level files (uncompressed
// beside the Draco primitives), every file valid without warnings.
TEST(ExportGlb, ResidualLayerIsOneMorePrimitiveOfTheSkinnedMesh) {
  const Template t = mannequin_with_chart();
  const DisplacementImage map = ripple_map(128);
  // A small patch beside the left forearm, weighted to the elbow and the wrist.
  TriangleMesh layer;
  layer.positions = {{0.5, 1.0, 0.10}, {0.6, 1.0, 0.10}, {0.5, 1.1, 0.10}, {0.6, 1.1, 0.12}};
  layer.faces = {{0, 1, 2}, {1, 3, 2}};
  layer.skin.resize(4);
  for (SkinInfluences& s : layer.skin) {
    s.bone = {kLElbow, kLWrist, 0, 0};
    s.weight = {0.75, 0.25, 0, 0};
  }
  compute_vertex_normals(layer);
  GlbExportSettings gs;
  gs.normal_map_settings.size = 128;
  gs.residual_layer = &layer;
  const fs::path dir = fs::path(::testing::TempDir());
  const fs::path avatar = dir / "with_layer.glb";
  ASSERT_TRUE(export_rigged_glb(t.mesh, t.skeleton, &map, nullptr, avatar.string(), gs).ok());
  auto rec = reconstruct_level(t.mesh, map, 1);
  ASSERT_TRUE(rec.ok()) << rec.status();
  const LevelGlbPaths paths{(dir / "with_layer_L1.glb").string(),
                            (dir / "with_layer_L1.draco.glb").string()};
  ASSERT_TRUE(export_level_glb(t.mesh, t.skeleton, *rec, &map, paths, gs).ok());
  for (const fs::path& out : {avatar, fs::path(paths.plain), fs::path(paths.draco)}) {
    EXPECT_TRUE(testing::passes_gltf_validator_decompressed(out)) << out;
    const nlohmann::json g = testing::glb_json_chunk(out);
    ASSERT_FALSE(g.is_discarded());
    ASSERT_EQ(g["meshes"].size(), 1u) << out;
    const nlohmann::json& prim = g["meshes"][0]["primitives"].back();
    EXPECT_GE(g["meshes"][0]["primitives"].size(), 2u) << out;
    EXPECT_FALSE(prim.contains("extensions")) << "the layer is not compressed";
    EXPECT_FALSE(prim["attributes"].contains("TEXCOORD_0")) << "the layer has no chart";
    EXPECT_EQ(g["accessors"][prim["attributes"]["POSITION"].get<int>()]["count"], 4);
    EXPECT_EQ(g["accessors"][prim["indices"].get<int>()]["count"], 6);
    const nlohmann::json& material = g["materials"][prim["material"].get<int>()];
    EXPECT_EQ(material["name"], "residual_layer");
    EXPECT_FALSE(material.contains("normalTexture"));
    EXPECT_NE(prim["material"], g["meshes"][0]["primitives"][0]["material"]);
    // The joints as the layer's skin names them, the weights in bytes summing to 255.
    const nlohmann::json& joints = g["accessors"][prim["attributes"]["JOINTS_0"].get<int>()];
    const nlohmann::json& view = g["bufferViews"][joints["bufferView"].get<int>()];
    const std::string bin = testing::glb_binary_chunk(out);
    const size_t at = view.value("byteOffset", 0) + joints.value("byteOffset", 0);
    EXPECT_EQ(static_cast<uint8_t>(bin[at]), kLElbow);
    EXPECT_EQ(static_cast<uint8_t>(bin[at + 1]), kLWrist);
  }
}

TEST(ExportGlb, EachLevelIsAFileOfItsOwnPlainAndDracoBothValidWithoutWarnings) {
  const Template t = mannequin_with_chart();
  const DisplacementImage map = ripple_map(128);
  GlbExportSettings gs;
  gs.normal_map_settings.size = 128;
  for (int level = 1; level <= 2; ++level) {
    auto rec = reconstruct_level(t.mesh, map, level);
    ASSERT_TRUE(rec.ok()) << rec.status();
    const fs::path dir = fs::path(::testing::TempDir());
    const std::string name = "level" + std::to_string(level);
    const LevelGlbPaths paths{(dir / (name + ".glb")).string(),
                              (dir / (name + ".draco.glb")).string()};
    const Status s = export_level_glb(t.mesh, t.skeleton, *rec, &map, paths, gs);
    ASSERT_TRUE(s.ok()) << s;
    for (const bool compressed : {false, true}) {
      const fs::path out = compressed ? paths.draco : paths.plain;
      EXPECT_TRUE(passes_gltf_validator_without_warnings(out)) << out;
      const nlohmann::json g = testing::glb_json_chunk(out);
      ASSERT_FALSE(g.is_discarded());
      ASSERT_EQ(g["meshes"].size(), 1u) << "one level per file: nothing drawn on top of it";
      ASSERT_EQ(g["materials"].size(), 1u);
      EXPECT_EQ(g["materials"][0]["pbrMetallicRoughness"]["metallicFactor"].get<double>(), 0.0)
          << "a matte material, not glTF's default metal";
      EXPECT_TRUE(g["materials"][0].contains("normalTexture")) << "the normal map";
      const nlohmann::json& prim = g["meshes"][0]["primitives"][0];
      for (const char* a : {"POSITION", "NORMAL", "TEXCOORD_0", "TANGENT", "JOINTS_0", "WEIGHTS_0"})
        EXPECT_TRUE(prim["attributes"].contains(a)) << a;
      for (const nlohmann::json& p : g["meshes"][0]["primitives"]) {
        const int vertices = g["accessors"][p["attributes"]["POSITION"].get<int>()]["count"];
        const int index_type = g["accessors"][p["indices"].get<int>()]["componentType"];
        EXPECT_EQ(index_type, compressed || vertices <= 65535 ? 5123 : 5125)
            << "16-bit indices where they fit, always under Draco";
        EXPECT_EQ(p["material"], 0);
      }
      EXPECT_EQ(g.contains("extensionsRequired"), compressed) << "Draco only where compressed";
      if (!compressed) continue;
      std::string error;
      const fs::path decoded = testing::decompress_draco_glb(out, &error);
      ASSERT_FALSE(decoded.empty()) << error;
      EXPECT_TRUE(passes_gltf_validator_without_warnings(decoded))
          << "the decompressed level: no zero-weight joints, unit normals and tangents";
    }
  }
  // The same level, plain and compressed, rendered through a standard reader: alike.
  auto rec = reconstruct_level(t.mesh, map, 1);
  ASSERT_TRUE(rec.ok());
  const fs::path plain = fs::path(::testing::TempDir()) / "level1.glb";
  const auto read = testing::read_standard_primitive(plain);
  ASSERT_TRUE(read.ok()) << read.status();
  EXPECT_EQ(read->mesh.face_count(), rec->mesh.face_count());
  EXPECT_EQ(read->tangents.size(), read->mesh.positions.size());
}

TEST(ExportGlb, RejectsALevelThatIsNoSubdivisionOfTheControl) {
  const Template t = mannequin_with_chart();
  const DisplacementImage map = ripple_map(64);
  auto rec = reconstruct_level(t.mesh, map, 1);
  ASSERT_TRUE(rec.ok());
  rec->mesh.faces.pop_back();
  rec->mesh.uv_faces.pop_back();
  const fs::path out = fs::path(::testing::TempDir()) / "bad_level.glb";
  EXPECT_EQ(export_level_glb(t.mesh, t.skeleton, *rec, &map, {out.string(), ""}).code(),
            absl::StatusCode::kInvalidArgument);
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
