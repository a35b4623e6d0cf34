// End to end through the CLI: `scanrig run` on a synthetic subject into a folder, then
// `scanrig animate FOLDER --bvh cmu_12_03.bvh --level 2 --out DIR --frames 5`, for both
// templates: exit codes, the frame meshes closed, manifold and standing on the floor, every .glb
// of the run (the Draco levels decompressed too) and the animated one valid without warnings, and
// all of them loaded by assimp and three.js.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "animate/gltf_clients.h"
#include "animate/gltf_validator.h"
#include "core/file_io.h"
#include "io/mesh_file.h"
#include "mesh/measure.h"
#include "mesh/topology.h"
#include "model/template.h"
#include "pipeline/pipeline_support.h"
#include "support/test_data.h"
#include "synth/synth.h"

namespace scanrig {
namespace {

namespace fs = std::filesystem;

// Runs `scanrig ARGS`, output to `log`; the exit code, or -1 if it did not exit normally.
int run_cli(const std::string& args, const fs::path& log) {
  const std::string cmd =
      std::string("'") + SCANRIG_CLI_EXE + "' " + args + " > '" + log.string() + "' 2>&1";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

std::string text_of(const fs::path& path) { return read_file(path.string()).value_or(""); }

// Single-quoted for the shell. (Built by appending: "'" + s + "'" trips GCC 12's -Wrestrict.)
std::string in_quotes(const fs::path& p) {
  std::string out(1, '\'');
  out.append(p.string());
  out.push_back('\'');
  return out;
}

// `animate_flags` are added to scanrig animate's command line.
void run_then_animate(const Template& tmpl, const std::string& makehuman_dir, const fs::path& bvh,
                      const std::string& animate_flags = "") {
  const fs::path dir = fs::path(::testing::TempDir()) / ("cli_run_animate_" + tmpl.name);
  fs::remove_all(dir);
  testing::write_small_subject(tmpl, dir / "subject", 5);
  if (::testing::Test::HasFatalFailure()) return;
  // Levels 0-2 only: animate reconstructs its level 2 itself, and L3-L4 are most of a run.
  nlohmann::json settings = nlohmann::json::parse(testing::kFastPipelineSettings);
  settings["max_level"] = 2;
  std::ofstream(dir / "settings.json") << settings.dump();
  const std::string mh =
      makehuman_dir.empty() ? "" : " --makehuman-dir " + in_quotes(makehuman_dir);

  const fs::path result = dir / "result";
  const int run_rc =
      run_cli("run " + in_quotes(dir / "subject" / "scan.drc") + " --landmarks " +
                  in_quotes(dir / "subject" / "landmarks.json") + " --template " + tmpl.name + mh +
                  " --settings " + in_quotes(dir / "settings.json") + " --out " + in_quotes(result),
              dir / "run.log");
  ASSERT_EQ(run_rc, 0) << "scanrig run failed:\n" << text_of(dir / "run.log");
  EXPECT_NE(text_of(dir / "run.log").find("export    "), std::string::npos)
      << "the summary has the export line";
  for (const char* name :
       {"report.json", "avatar.glb", "avatar_L2.glb", "avatar_L2.draco.glb", "preview_fitted.png",
        "preview_levels.png", "preview_heatmap_L2.png", "preview_displacement.png"}) {
    EXPECT_TRUE(fs::exists(result / name)) << tmpl.name << ": scanrig run wrote no " << name;
  }
  // Every glb of the run, the Draco levels decompressed too.
  std::vector<fs::path> glbs;
  for (const auto& e : fs::directory_iterator(result))
    if (e.path().extension() == ".glb") glbs.push_back(e.path());
  std::sort(glbs.begin(), glbs.end());
  EXPECT_EQ(glbs.size(), 7u)
      << "avatar.glb and levels 1-3 (export.draco_max_level), plain and Draco";
  for (const fs::path& glb : glbs)
    EXPECT_TRUE(testing::passes_gltf_validator_decompressed(glb)) << tmpl.name;

  const fs::path frames = dir / "frames";
  const int animate_rc =
      run_cli("animate " + in_quotes(result) + " --bvh " + in_quotes(bvh) + " --level 2 --out " +
                  in_quotes(frames) + " --frames 5" + mh + animate_flags,
              dir / "animate.log");
  ASSERT_EQ(animate_rc, 0) << "scanrig animate failed:\n" << text_of(dir / "animate.log");
  int written = 0;
  for (const auto& e : fs::directory_iterator(frames)) written += e.path().extension() == ".ply";
  if (animate_flags.find("--loop") == std::string::npos) {
    EXPECT_EQ(written, 5) << "--frames 5 writes five frames";
  } else {
    EXPECT_NE(text_of(dir / "animate.log").find("loop: "), std::string::npos)
        << "the loop's line:\n"
        << text_of(dir / "animate.log");
    EXPECT_GE(written, 3) << "a loop keeps at least the first half";
    EXPECT_LE(written, 5);
  }
  // Feet on the floor the animation plants them on, the rest control's lowest vertex (avatar.glb
  // is that control: its POSITION minimum): in every frame the detail surface's lowest vertex,
  // the standing foot's sole, within 1 cm of it.
  const nlohmann::json avatar = testing::glb_json_chunk(result / "avatar.glb");
  ASSERT_FALSE(avatar.is_discarded());
  const int position = avatar["meshes"][0]["primitives"][0]["attributes"]["POSITION"].get<int>();
  const double floor_y_m = avatar["accessors"][position]["min"][1].get<double>();
  int64_t vertices = -1;
  for (int f = 0; f < written; ++f) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%04d.ply", f);
    const StatusOr<TriangleMesh> frame = read_mesh(frames / name);
    ASSERT_TRUE(frame.ok()) << tmpl.name << " " << name << ": " << frame.status();
    const TopologyReport topology = analyze_topology(*frame);
    EXPECT_TRUE(topology.closed())
        << tmpl.name << " " << name << ": " << topology.boundary_edge_count << " boundary edges";
    EXPECT_TRUE(topology.manifold()) << tmpl.name << " " << name << " is not manifold";
    const double sole_m = compute_bounds(*frame).min.y - floor_y_m;
    std::printf("%s %s: lowest vertex %.3f cm from the floor\n", tmpl.name.c_str(), name,
                100 * sole_m);
    EXPECT_LT(std::abs(sole_m), 0.01) << tmpl.name << " " << name << ": the standing foot (m)";
    if (vertices >= 0) {
      EXPECT_EQ(frame->vertex_count(), vertices) << "frames share the topology";
    }
    vertices = frame->vertex_count();
  }
  EXPECT_TRUE(testing::passes_gltf_validator_without_warnings(frames / "animated.glb"))
      << tmpl.name;
  // The run's files and the animated one in the clients: the clip binds to the bones in three.js
  // (no PropertyBinding warnings) and assimp reads each joint's channel.
  glbs.push_back(frames / "animated.glb");
  const std::string missing = testing::expect_clients_load(glbs);
  if (!missing.empty()) GTEST_SKIP() << "glTF clients not run: " << missing;
}

TEST(CliRunAnimate, MannequinSubject) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);  // for the motion-capture clip
  const StatusOr<Template> tmpl = load_template("mannequin");
  ASSERT_TRUE(tmpl.ok()) << tmpl.status();
  run_then_animate(*tmpl, "", data / "mocap" / "cmu_12_03.bvh", " --loop --root-bone");
}

TEST(CliRunAnimate, MakehumanSubject) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);  // the MakeHuman files and the clip
  const std::string mh_dir = (data / "base_model").string();
  const StatusOr<Template> tmpl = load_template("makehuman", mh_dir);
  ASSERT_TRUE(tmpl.ok()) << tmpl.status();
  run_then_animate(*tmpl, mh_dir, data / "mocap" / "cmu_12_03.bvh", " --t-pose");
}

}  // namespace
}  // namespace scanrig
