// Template invariants, the file format's round trip and its error messages.
#include "model/template.h"

#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>

#include "core/file_io.h"
#include "model/landmarks.h"
#include "model/template_io.h"

namespace scanrig {
namespace {

namespace fs = std::filesystem;

const Template& mannequin() {
  static const Template t = [] {
    auto r = load_template("mannequin");
    EXPECT_TRUE(r.ok()) << r.status();
    return r.ok() ? *r : Template{};
  }();
  return t;
}

fs::path temp_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() /
                       ("scanrig_template_test_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string read_text(const fs::path& p) { return read_file(p.string()).value_or(""); }
void write_text(const fs::path& p, const std::string& s) {
  std::ofstream out(p, std::ios::binary);
  out << s;
}

std::string message(const Status& s) { return std::string(s.message()); }

void expect_templates_equal(const Template& a, const Template& b) {
  ASSERT_EQ(a.mesh.vertex_count(), b.mesh.vertex_count()) << "vertex count changed";
  ASSERT_EQ(a.mesh.face_count(), b.mesh.face_count()) << "face count changed";
  ASSERT_EQ(a.mesh.uvs.size(), b.mesh.uvs.size()) << "UV count changed";
  EXPECT_EQ(a.name, b.name) << "name changed";
  EXPECT_EQ(a.provenance, b.provenance) << "provenance changed";
  for (int32_t i = 0; i < a.mesh.vertex_count(); ++i) {
    ASSERT_LT(distance(a.mesh.positions[i], b.mesh.positions[i]), 1e-6) << "position " << i;
    ASSERT_LT(distance(a.mesh.normals[i], b.mesh.normals[i]), 1e-6) << "normal " << i;
    for (int k = 0; k < 4; ++k) {
      ASSERT_NEAR(a.mesh.skin[i].weight[k], b.mesh.skin[i].weight[k], 1e-6) << "weight " << i;
      if (a.mesh.skin[i].weight[k] > 0) {
        ASSERT_EQ(a.mesh.skin[i].bone[k], b.mesh.skin[i].bone[k]) << "bone of vertex " << i;
      }
    }
  }
  for (size_t i = 0; i < a.mesh.uvs.size(); ++i) {
    ASSERT_NEAR(a.mesh.uvs[i].x, b.mesh.uvs[i].x, 1e-6) << "uv " << i;
    ASSERT_NEAR(a.mesh.uvs[i].y, b.mesh.uvs[i].y, 1e-6) << "uv " << i;
  }
  EXPECT_EQ(a.mesh.faces, b.mesh.faces) << "faces changed";
  EXPECT_EQ(a.mesh.uv_faces, b.mesh.uv_faces) << "UV faces changed";
  for (int j = 0; j < kJointCount; ++j) {
    const JointSpec &x = a.skeleton.joints[j], &y = b.skeleton.joints[j];
    EXPECT_EQ(x.parent, y.parent) << "parent of joint " << j;
    EXPECT_LT(distance(x.rest_position, y.rest_position), 1e-6) << "rest position of " << j;
    EXPECT_EQ(x.length_group, y.length_group) << "length group of " << j;
    EXPECT_LT(distance(x.segment_axis, y.segment_axis), 1e-12) << "segment axis of " << j;
    ASSERT_EQ(x.dofs.size(), y.dofs.size()) << "DOF count of " << j;
    for (size_t d = 0; d < x.dofs.size(); ++d) {
      EXPECT_EQ(x.dofs[d].name, y.dofs[d].name) << "DOF name";
      EXPECT_LT(distance(x.dofs[d].axis, y.dofs[d].axis), 1e-12) << "DOF axis " << x.dofs[d].name;
      EXPECT_DOUBLE_EQ(x.dofs[d].lower_rad, y.dofs[d].lower_rad) << x.dofs[d].name;
      EXPECT_DOUBLE_EQ(x.dofs[d].upper_rad, y.dofs[d].upper_rad) << x.dofs[d].name;
    }
  }
  for (int g = 0; g < kLengthGroupCount; ++g) {
    EXPECT_DOUBLE_EQ(a.skeleton.length_groups[g].rest_length_m,
                     b.skeleton.length_groups[g].rest_length_m)
        << "length group " << g;
    EXPECT_DOUBLE_EQ(a.skeleton.length_groups[g].lower_m, b.skeleton.length_groups[g].lower_m);
    EXPECT_DOUBLE_EQ(a.skeleton.length_groups[g].upper_m, b.skeleton.length_groups[g].upper_m);
  }
  ASSERT_EQ(a.skeleton.sites.size(), b.skeleton.sites.size()) << "site count";
  for (size_t s = 0; s < a.skeleton.sites.size(); ++s) {
    EXPECT_EQ(a.skeleton.sites[s].name, b.skeleton.sites[s].name) << "site name";
    EXPECT_EQ(a.skeleton.sites[s].joint, b.skeleton.sites[s].joint) << "site joint";
    EXPECT_LT(distance(a.skeleton.sites[s].rest_position, b.skeleton.sites[s].rest_position), 1e-12)
        << "site position";
  }
  ASSERT_EQ(a.landmarks.size(), b.landmarks.size()) << "landmark count";
  for (size_t l = 0; l < a.landmarks.size(); ++l) {
    EXPECT_EQ(a.landmarks[l].name, b.landmarks[l].name) << "landmark name";
    EXPECT_EQ(a.landmarks[l].kind, b.landmarks[l].kind) << a.landmarks[l].name;
    EXPECT_LT(distance(landmark_rest_position(a, a.landmarks[l]),
                       landmark_rest_position(b, b.landmarks[l])),
              1e-6)
        << "landmark " << a.landmarks[l].name << " moved";
  }
}

TEST(TemplateTest, MannequinSatisfiesEveryInvariant) {
  const Template& t = mannequin();
  ASSERT_GT(t.mesh.vertex_count(), 0) << "no mannequin";
  const Status s = validate_template(t);
  EXPECT_TRUE(s.ok()) << s;
  const UvChartStats uv = uv_chart_stats(t.mesh);
  EXPECT_EQ(uv.chart_count, 1) << "the pelt is not one chart";
  EXPECT_EQ(uv.flipped_triangles, 0) << "flipped UV triangles";
  EXPECT_EQ(uv.boundary_crossings, 0) << "the chart overlaps itself";
  // The symmetric Dirichlet refinement with its boundary barrier (mesh/pelt_uv.h); these
  // bounds fail if it regresses to the ARAP-only chart (mean 1.41, max 14.8).
  EXPECT_LT(uv.mean_stretch, 1.25) << "pelt too distorted (symmetric Dirichlet gives 1.16)";
  EXPECT_LT(uv.max_stretch, 4.0) << "pelt has a badly stretched triangle (measured 2.76)";
  std::printf("mannequin: %d vertices, %d faces, %zu UVs, stretch mean %.3f max %.3f\n",
              t.mesh.vertex_count(), t.mesh.face_count(), t.mesh.uvs.size(), uv.mean_stretch,
              uv.max_stretch);
  for (const LandmarkInfo& info : landmark_vocabulary()) {
    bool found = false;
    for (const LandmarkDefinition& d : t.landmarks) found = found || d.name == info.name;
    EXPECT_TRUE(found) << "landmark " << info.name << " is not defined";
  }
}

TEST(TemplateTest, MannequinSeamsFormATreeThatCutsADisk) {
  const Template& t = mannequin();
  ASSERT_GT(t.mesh.vertex_count(), 0) << "no mannequin";
  auto seams = humanoid_seams(t);
  ASSERT_TRUE(seams.ok()) << seams.status();
  auto cut = cut_along_seams(t.mesh, *seams);
  ASSERT_TRUE(cut.ok()) << cut.status();
  EXPECT_EQ(cut->euler_characteristic, 1) << "the cut mannequin is not a disk";
  // The seams reach the five extremities.
  std::set<int32_t> seam_vertices;
  for (const Edge& e : *seams) seam_vertices.insert(e.begin(), e.end());
  for (const SiteSpec& site : t.skeleton.sites) {
    double best = 1e300;
    for (int32_t v : seam_vertices)
      best = std::min(best, distance(t.mesh.positions[v], site.rest_position));
    EXPECT_LT(best, 0.05) << "no seam reaches " << site.name;
  }
}

TEST(TemplateTest, WriteReadRoundTripIsEqual) {
  const Template& t = mannequin();
  ASSERT_GT(t.mesh.vertex_count(), 0) << "no mannequin";
  const fs::path dir = temp_dir("roundtrip");
  ASSERT_TRUE(write_template(t, dir.string()).ok()) << write_template(t, dir.string());
  EXPECT_TRUE(fs::exists(dir / "mannequin.glb")) << "no glb written";
  EXPECT_TRUE(fs::exists(dir / "mannequin.template.json")) << "no sidecar written";
  auto back = read_template(dir.string(), "mannequin");
  ASSERT_TRUE(back.ok()) << back.status();
  expect_templates_equal(t, *back);
  auto by_path = load_template((dir / "mannequin.glb").string());
  ASSERT_TRUE(by_path.ok()) << by_path.status();
  EXPECT_EQ(by_path->mesh.vertex_count(), t.mesh.vertex_count()) << "load_template by path";
  fs::remove_all(dir);
}

// Writes the mannequin, applies `corrupt` to the files, and expects read_template to fail with
// a message containing `expected`.
void expect_corruption_rejected(const std::string& label,
                                const std::function<void(const fs::path&)>& corrupt,
                                const std::string& expected) {
  const Template& t = mannequin();
  ASSERT_GT(t.mesh.vertex_count(), 0) << "no mannequin";
  const fs::path dir = temp_dir(label);
  ASSERT_TRUE(write_template(t, dir.string()).ok()) << label;
  corrupt(dir);
  auto r = read_template(dir.string(), "mannequin");
  ASSERT_FALSE(r.ok()) << label << ": corrupted template was accepted";
  EXPECT_NE(message(r.status()).find(expected), std::string::npos)
      << label << ": message does not say '" << expected << "': " << r.status();
  fs::remove_all(dir);
}

void edit_sidecar(const fs::path& dir, const std::string& from, const std::string& to) {
  const fs::path p = dir / "mannequin.template.json";
  std::string s = read_text(p);
  const size_t at = s.find(from);
  ASSERT_NE(at, std::string::npos) << "sidecar has no '" << from << "'";
  s.replace(at, from.size(), to);
  write_text(p, s);
}

// Loads the glb with tinygltf, lets `edit` change it, writes it back.
void edit_glb(const fs::path& dir, const std::function<void(tinygltf::Model&)>& edit) {
  tinygltf::TinyGLTF gltf;
  tinygltf::Model m;
  std::string err, warn;
  const std::string path = (dir / "mannequin.glb").string();
  ASSERT_TRUE(gltf.LoadBinaryFromFile(&m, &err, &warn, path)) << err;
  edit(m);
  ASSERT_TRUE(gltf.WriteGltfSceneToFile(&m, path, false, true, false, true)) << "rewrite glb";
}

float* accessor_floats(tinygltf::Model& m, int accessor) {
  const tinygltf::Accessor& a = m.accessors[accessor];
  const tinygltf::BufferView& v = m.bufferViews[a.bufferView];
  return reinterpret_cast<float*>(m.buffers[v.buffer].data.data() + v.byteOffset + a.byteOffset);
}

TEST(TemplateTest, MissingFilesGiveNotFound) {
  expect_corruption_rejected(
      "no_glb", [](const fs::path& d) { fs::remove(d / "mannequin.glb"); }, "mannequin.glb");
  expect_corruption_rejected(
      "no_json", [](const fs::path& d) { fs::remove(d / "mannequin.template.json"); }, "sidecar");
  auto r = read_template("/nonexistent/dir", "mannequin");
  EXPECT_EQ(r.status().code(), absl::StatusCode::kNotFound) << r.status();
}

TEST(TemplateTest, CorruptedSidecarsAreRejectedWithAReason) {
  expect_corruption_rejected(
      "garbage_json",
      [](const fs::path& d) { write_text(d / "mannequin.template.json", "{not json"); },
      "not a JSON object");
  expect_corruption_rejected(
      "unknown_landmark", [](const fs::path& d) { edit_sidecar(d, "\"fdp_9.3\"", "\"fdp_99.9\""); },
      "'fdp_99.9' is not a known landmark");
  expect_corruption_rejected(
      "missing_group", [](const fs::path& d) { edit_sidecar(d, "\"thigh\":", "\"thi\":"); },
      "$.length_groups.thigh is missing");
  expect_corruption_rejected(
      "wrong_type",
      [](const fs::path& d) {
        edit_sidecar(d,
                     "\"max_root_translation_m\": ", "\"max_root_translation_m\": \"x\", \"y\": ");
      },
      "max_root_translation_m must be a finite number");
  expect_corruption_rejected(
      "wrong_version",
      [](const fs::path& d) { edit_sidecar(d, "\"version\": 1", "\"version\": 7"); },
      "$.version must be 1");
  expect_corruption_rejected(
      "vertex_map_short",
      [](const fs::path& d) { edit_sidecar(d, "\"position\": [\n", "\"position\": [\n  0,\n"); },
      "vertex map");
  expect_corruption_rejected(
      "bad_dof_bounds",
      [](const fs::path& d) { edit_sidecar(d, "\"lower_rad\": ", "\"lower_rad\": 5.0, \"x\": "); },
      "skeleton");
}

TEST(TemplateTest, CorruptedGlbsAreRejectedWithAReason) {
  expect_corruption_rejected(
      "truncated_glb",
      [](const fs::path& d) {
        const std::string s = read_text(d / "mannequin.glb");
        write_text(d / "mannequin.glb", s.substr(0, s.size() / 2));
      },
      "not a valid glTF binary");
  expect_corruption_rejected(
      "garbage_glb",
      [](const fs::path& d) { write_text(d / "mannequin.glb", std::string(5000, 'x')); },
      "not a valid glTF binary");
  expect_corruption_rejected(
      "weights_not_one",
      [](const fs::path& d) {
        edit_glb(d, [](tinygltf::Model& m) {
          float* w = accessor_floats(m, m.meshes[0].primitives[0].attributes["WEIGHTS_0"]);
          w[0] *= 0.5f;
        });
      },
      "sum to");
  expect_corruption_rejected(
      "five_influences",
      [](const fs::path& d) {
        edit_glb(d, [](tinygltf::Model& m) {
          auto& attrs = m.meshes[0].primitives[0].attributes;
          attrs["JOINTS_1"] = attrs["JOINTS_0"];
          attrs["WEIGHTS_1"] = attrs["WEIGHTS_0"];
        });
      },
      "more than 4 influences");
  expect_corruption_rejected(
      "flipped_uv",
      [](const fs::path& d) {
        edit_glb(d, [](tinygltf::Model& m) {
          auto& a = m.accessors[m.meshes[0].primitives[0].attributes["TEXCOORD_0"]];
          float* uv = accessor_floats(m, m.meshes[0].primitives[0].attributes["TEXCOORD_0"]);
          for (size_t i = 0; i < a.count; ++i) uv[2 * i] = 1.0f - uv[2 * i];  // mirror u
        });
      },
      "flipped");
  expect_corruption_rejected(
      "open_mesh",
      [](const fs::path& d) {
        edit_glb(d, [](tinygltf::Model& m) {
          auto& prim = m.meshes[0].primitives[0];
          m.accessors[prim.indices].count -= 3;  // drop the last triangle
        });
      },
      "open");
  expect_corruption_rejected(
      "renamed_joint",
      [](const fs::path& d) { edit_glb(d, [](tinygltf::Model& m) { m.nodes[5].name = "elbow"; }); },
      "'elbow' is not an H-Anim joint");
  expect_corruption_rejected(
      "index_out_of_range",
      [](const fs::path& d) {
        edit_glb(d, [](tinygltf::Model& m) {
          auto& prim = m.meshes[0].primitives[0];
          const auto& a = m.accessors[prim.indices];
          const auto& v = m.bufferViews[a.bufferView];
          uint32_t* idx = reinterpret_cast<uint32_t*>(m.buffers[0].data.data() + v.byteOffset);
          idx[0] = 1u << 30;
        });
      },
      "refers to vertex");
}

TEST(TemplateTest, ValidateNamesTheProblem) {
  const Template& good = mannequin();
  ASSERT_GT(good.mesh.vertex_count(), 0) << "no mannequin";
  auto check = [&](const std::string& label, const std::function<void(Template&)>& edit,
                   const std::string& expected) {
    Template t = good;
    edit(t);
    const Status s = validate_template(t);
    ASSERT_FALSE(s.ok()) << label << " was accepted";
    EXPECT_NE(message(s).find(expected), std::string::npos) << label << ": " << s;
  };
  check(
      "weights", [](Template& t) { t.mesh.skin[3].weight[0] += 0.5; }, "sum to");
  check(
      "bone",
      [](Template& t) {
        t.mesh.skin[3].bone[0] = 40;
        t.mesh.skin[3].weight[0] = std::max(t.mesh.skin[3].weight[0], 0.1);
      },
      "bone 40");
  check(
      "open", [](Template& t) { t.mesh.faces.pop_back(), t.mesh.uv_faces.pop_back(); }, "open");
  check(
      "unknown landmark", [](Template& t) { t.landmarks[0].name = "l_tail"; },
      "unknown landmark name 'l_tail'");
  check(
      "undefined landmark", [](Template& t) { t.landmarks.pop_back(); }, "is not defined");
  check(
      "duplicate landmark", [](Template& t) { t.landmarks.push_back(t.landmarks[0]); },
      "defined twice");
  check(
      "uv range", [](Template& t) { t.mesh.uvs[0].x = 1.5; }, "outside [0,1]^2");
  check(
      "no uv", [](Template& t) { t.mesh.uvs.clear(), t.mesh.uv_faces.clear(); }, "no UV");
  check(
      "normals", [](Template& t) { t.mesh.normals.pop_back(); }, "normal array has");
  check(
      "barycentric",
      [](Template& t) {
        for (auto& d : t.landmarks)
          if (d.kind == LandmarkDefinition::Kind::kSurface) {
            d.barycentric = {0.7, 0.7, -0.4};
            break;
          }
      },
      "barycentric");
  check(
      "skeleton", [](Template& t) { t.skeleton.joints[kLElbow].dofs.clear(); }, "skeleton");
}

TEST(TemplateTest, LoadTemplateNamesWhatIsWrong) {
  auto unknown = load_template("nosuch");
  ASSERT_FALSE(unknown.ok()) << "an unknown name was accepted";
  EXPECT_NE(message(unknown.status()).find("unknown template"), std::string::npos)
      << unknown.status();
  ::unsetenv("SCANRIG_MAKEHUMAN_DIR");
  auto mh = load_template("makehuman");
  ASSERT_FALSE(mh.ok()) << "makehuman without a folder was accepted";
  EXPECT_NE(message(mh.status()).find("SCANRIG_MAKEHUMAN_DIR"), std::string::npos) << mh.status();
  auto missing = load_template("makehuman", "/nonexistent/makehuman");
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound) << missing.status();
  EXPECT_FALSE(write_template(Template{}, temp_dir("empty").string()).ok())
      << "an empty template was written";
}

}  // namespace
}  // namespace scanrig
