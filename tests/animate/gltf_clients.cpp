#include "animate/gltf_clients.h"

#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <set>

#include "animate/gltf_validator.h"

namespace scanrig::testing {
namespace {

namespace fs = std::filesystem;

std::string quoted(const std::string& s) {
  std::string out(1, '\'');
  out.append(s);
  out.push_back('\'');
  return out;
}

bool on_path(const char* tool) {
  return std::system(("command -v " + std::string(tool) + " > /dev/null 2>&1").c_str()) == 0;
}

// The integer after "Label:" in assimp's summary, or -1.
int count_after(const std::string& text, const std::string& label) {
  const size_t at = text.find("\n" + label);
  if (at == std::string::npos) return -1;
  return std::atoi(text.c_str() + at + 1 + label.size());
}

}  // namespace

std::string threejs_missing() {
  if (!on_path("chromium")) return "chromium is not installed (deploy/install-deps.sh installs it)";
  if (!on_path("node") || !on_path("npm")) return "node and npm are not installed";
  return "";
}

::testing::AssertionResult loads_in_threejs(const std::vector<fs::path>& files) {
  // Built by appending: "x" + quoted(...) trips GCC 12's -Wrestrict.
  std::string cmd = "SCANRIG_THREEJS_DIR=";
  cmd.append(quoted(std::string(SCANRIG_BINARY_DIR) + "/tools/threejs"));
  cmd.append(" bash ");
  cmd.append(quoted(std::string(SCANRIG_SOURCE_DIR) + "/deploy/threejs-load.sh"));
  for (const fs::path& f : files) {
    cmd.push_back(' ');
    cmd.append(quoted(f.string()));
  }
  std::string output;
  const int rc = run_logged(cmd, "threejs-load", &output);
  std::printf("%s", output.c_str());
  if (rc != 0) {
    return ::testing::AssertionFailure() << "threejs-load.sh exit status " << rc << ":\n" << output;
  }
  return ::testing::AssertionSuccess() << output;
}

std::string assimp_missing() {
  return on_path("assimp") ? "" : "assimp is not installed (deploy/install-deps.sh installs it)";
}

::testing::AssertionResult read_by_assimp(const fs::path& file, AssimpInfo* info, bool raw) {
  std::string output;
  const int rc = run_logged("assimp info " + quoted(file.string()) + (raw ? " -r" : ""),
                            file.filename().string() + ".assimp", &output);
  if (rc != 0 || output.find("Importing file ...                   OK") == std::string::npos) {
    return ::testing::AssertionFailure() << "assimp info " << file << ": exit status " << rc << "\n"
                                         << output;
  }
  info->meshes = count_after(output, "Meshes:");
  info->vertices = count_after(output, "Vertices:");
  info->faces = count_after(output, "Faces:");
  info->bones = count_after(output, "Bones:");
  info->animations = count_after(output, "Animations:");
  info->animation_channels = count_after(output, "Animation Channels:");
  return ::testing::AssertionSuccess();
}

::testing::AssertionResult assimp_reads_as_written(const fs::path& file) {
  const nlohmann::json g = glb_json_chunk(file);
  if (g.is_discarded()) return ::testing::AssertionFailure() << file << " is not a glb";
  AssimpInfo got;
  if (::testing::AssertionResult read = read_by_assimp(file, &got); !read) return read;
  if (::testing::AssertionResult read = read_by_assimp(file, &got, /*raw=*/true); !read)
    return read;
  AssimpInfo want;
  want.meshes = want.vertices = want.faces = want.bones = 0;
  for (const auto& mesh : g.value("meshes", nlohmann::json::array())) {
    for (const auto& prim : mesh["primitives"]) {
      ++want.meshes;  // assimp makes a mesh of each primitive
      want.vertices +=
          g["accessors"][prim["attributes"]["POSITION"].get<int>()]["count"].get<int>();
      want.faces += g["accessors"][prim["indices"].get<int>()]["count"].get<int>() / 3;
    }
  }
  for (const auto& node : g.value("nodes", nlohmann::json::array())) {
    if (!node.contains("mesh") || !node.contains("skin")) continue;
    const size_t primitives = g["meshes"][node["mesh"].get<int>()]["primitives"].size();
    want.bones += static_cast<int>(g["skins"][node["skin"].get<int>()]["joints"].size() *
                                   primitives);  // assimp gives each mesh the skin's bones
  }
  const nlohmann::json animations = g.value("animations", nlohmann::json::array());
  want.animations = static_cast<int>(animations.size());
  std::set<std::pair<size_t, int>> targets;  // assimp has a channel per animated node
  for (size_t a = 0; a < animations.size(); ++a)
    for (const auto& channel : animations[a]["channels"])
      targets.insert({a, channel["target"]["node"].get<int>()});
  want.animation_channels = static_cast<int>(targets.size());
  const auto differs = [&](const char* what, int assimp, int gltf) {
    return ::testing::AssertionFailure()
           << file << ": assimp reads " << assimp << " " << what << ", the file has " << gltf;
  };
  if (got.meshes != want.meshes) return differs("meshes", got.meshes, want.meshes);
  if (got.vertices != want.vertices) return differs("vertices", got.vertices, want.vertices);
  if (got.faces != want.faces) return differs("faces", got.faces, want.faces);
  if (got.bones != want.bones) return differs("bones", got.bones, want.bones);
  if (got.animations != want.animations)
    return differs("animations", got.animations, want.animations);
  if (got.animation_channels != want.animation_channels)
    return differs("animation channels", got.animation_channels, want.animation_channels);
  std::printf(
      "assimp %s: %d meshes, %d vertices, %d faces, %d bones, %d animations (%d channels)\n",
      file.filename().c_str(), got.meshes, got.vertices, got.faces, got.bones, got.animations,
      got.animation_channels);
  return ::testing::AssertionSuccess();
}

std::string expect_clients_load(const std::vector<fs::path>& files) {
  std::string missing = assimp_missing();
  if (missing.empty()) {
    for (const fs::path& f : files) EXPECT_TRUE(assimp_reads_as_written(f));
  }
  const std::string no_threejs = threejs_missing();
  if (no_threejs.empty()) {
    EXPECT_TRUE(loads_in_threejs(files));
  } else {
    missing += (missing.empty() ? "" : "; ") + no_threejs;
  }
  return missing;
}

}  // namespace scanrig::testing
