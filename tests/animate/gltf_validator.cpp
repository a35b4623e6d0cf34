#include "animate/gltf_validator.h"

#include <draco/compression/decode.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <utility>

#include "core/file_io.h"

namespace scanrig::testing {

int run_logged(const std::string& cmd, const std::string& log_name, std::string* output) {
  const std::filesystem::path log = std::filesystem::path(::testing::TempDir()) /
                                    (log_name + "." + std::to_string(getpid()) + ".log");
  const int rc = std::system((cmd + " > '" + log.string() + "' 2>&1").c_str());
  *output = read_file(log.string()).value_or("");
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

::testing::AssertionResult passes_gltf_validator(const std::filesystem::path& path) {
  const std::string cmd = std::string("SCANRIG_GLTF_VALIDATOR_DIR='") + SCANRIG_BINARY_DIR +
                          "/tools/gltf-validator' bash '" + SCANRIG_SOURCE_DIR +
                          "/deploy/gltf-validator.sh' '" + path.string() + "'";
  std::string text;
  const int rc = run_logged(cmd, path.filename().string() + ".validator", &text);
  std::printf("%s", text.c_str());
  if (rc != 0) {
    return ::testing::AssertionFailure()
           << "gltf-validator exit status " << rc << " for " << path << ":\n"
           << text;
  }
  return ::testing::AssertionSuccess() << text;
}

::testing::AssertionResult passes_gltf_validator_without_warnings(
    const std::filesystem::path& path) {
  ::testing::AssertionResult result = passes_gltf_validator(path);
  if (!result) return result;
  const std::string log = result.message();
  if (log.find(" 0 errors, 0 warnings") == std::string::npos) {
    return ::testing::AssertionFailure() << "gltf-validator warnings for " << path << ":\n" << log;
  }
  return result;
}

::testing::AssertionResult passes_gltf_validator_decompressed(const std::filesystem::path& path) {
  ::testing::AssertionResult result = passes_gltf_validator_without_warnings(path);
  if (!result) return result;
  const nlohmann::json g = glb_json_chunk(path);
  const bool compressed = !g.is_discarded() && g.contains("extensionsUsed") &&
                          std::find(g["extensionsUsed"].begin(), g["extensionsUsed"].end(),
                                    "KHR_draco_mesh_compression") != g["extensionsUsed"].end();
  if (!compressed) return result;
  std::string error;
  const std::filesystem::path decoded = decompress_draco_glb(path, &error);
  if (decoded.empty()) {
    return ::testing::AssertionFailure() << path << " does not decompress: " << error;
  }
  result = passes_gltf_validator_without_warnings(decoded);
  std::filesystem::remove(decoded);
  return result;
}

namespace {

// The glb's chunks: (JSON text, binary bytes); both empty if the file is not a glb.
std::pair<std::string, std::string> glb_chunks(const std::filesystem::path& path) {
  const std::string bytes = read_file(path.string()).value_or("");
  if (bytes.size() < 20 || bytes.compare(0, 4, "glTF") != 0 || bytes.compare(16, 4, "JSON") != 0) {
    return {};
  }
  uint32_t json_length = 0;
  std::memcpy(&json_length, bytes.data() + 12, 4);
  if (20 + size_t(json_length) > bytes.size()) return {};
  std::string bin;
  const size_t at = 20 + size_t(json_length);
  uint32_t bin_length = 0;
  if (at + 8 <= bytes.size() && bytes.compare(at + 4, 3, "BIN") == 0) {
    std::memcpy(&bin_length, bytes.data() + at, 4);
    if (at + 8 + size_t(bin_length) <= bytes.size()) bin = bytes.substr(at + 8, bin_length);
  }
  return {bytes.substr(20, json_length), bin};
}

}  // namespace

nlohmann::json glb_json_chunk(const std::filesystem::path& path) {
  const std::string text = glb_chunks(path).first;
  if (text.empty()) return nlohmann::json(nlohmann::json::value_t::discarded);
  return nlohmann::json::parse(text, nullptr, false);
}

std::string glb_binary_chunk(const std::filesystem::path& path) { return glb_chunks(path).second; }

std::filesystem::path decompress_draco_glb(const std::filesystem::path& path, std::string* error) {
  // nlohmann::json and the raw chunks, not tinygltf: the Debian tinygltf has no image decoder
  // and refuses a glb with embedded images.
  const char* kDraco = "KHR_draco_mesh_compression";
  nlohmann::json g = glb_json_chunk(path);
  std::string bin = glb_binary_chunk(path);
  if (g.is_discarded()) {
    *error = "not a glb";
    return {};
  }
  auto append = [&](const std::string& data, int target) {
    while (bin.size() % 4) bin.push_back('\0');
    nlohmann::json view = {
        {"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", data.size()}, {"target", target}};
    bin += data;
    g["bufferViews"].push_back(view);
    return static_cast<int>(g["bufferViews"].size()) - 1;
  };
  for (auto& mesh : g["meshes"]) {
    for (auto& prim : mesh["primitives"]) {
      if (!prim.contains("extensions") || !prim["extensions"].contains(kDraco)) continue;
      const nlohmann::json ext = prim["extensions"][kDraco];
      const nlohmann::json& view = g["bufferViews"].at(ext["bufferView"].get<int>());
      draco::DecoderBuffer db;
      db.Init(bin.data() + view.value("byteOffset", size_t{0}), view["byteLength"].get<size_t>());
      draco::Decoder decoder;
      auto decoded = decoder.DecodeMeshFromBuffer(&db);
      if (!decoded.ok()) {
        *error = "Draco: " + decoded.status().error_msg_string();
        return {};
      }
      const draco::Mesh& dm = *decoded.value();
      for (const auto& [name, id] : ext["attributes"].items()) {
        const auto* attribute = dm.GetAttributeByUniqueId(id.get<uint32_t>());
        if (!attribute || !prim["attributes"].contains(name)) {
          *error = "the Draco attribute " + name + " is missing";
          return {};
        }
        nlohmann::json& a = g["accessors"].at(prim["attributes"][name].get<int>());
        const std::string type = a["type"];
        const int n = type == "SCALAR" ? 1 : type == "VEC2" ? 2 : type == "VEC3" ? 3 : 4;
        std::string data;
        for (uint32_t p = 0; p < dm.num_points(); ++p) {
          const auto value = attribute->mapped_index(draco::PointIndex(p));
          if (a["componentType"] == 5126) {
            float v[4] = {0, 0, 0, 0};
            attribute->ConvertValue<float>(value, static_cast<int8_t>(n), v);
            data.append(reinterpret_cast<const char*>(v), 4 * n);
          } else if (a["componentType"] == 5121) {
            uint8_t v[4] = {0, 0, 0, 0};
            attribute->ConvertValue<uint8_t>(value, static_cast<int8_t>(n), v);
            data.append(reinterpret_cast<const char*>(v), n);
          } else {
            *error = "an attribute component type this decoder lacks";
            return {};
          }
        }
        a["bufferView"] = append(data, 34962);
      }
      nlohmann::json& ia = g["accessors"].at(prim["indices"].get<int>());
      std::string data;
      for (draco::FaceIndex f(0); f < dm.num_faces(); ++f) {
        for (int k = 0; k < 3; ++k) {
          const uint32_t v = dm.face(f)[k].value();
          if (ia["componentType"] == 5123) {
            const auto s16 = static_cast<uint16_t>(v);
            data.append(reinterpret_cast<const char*>(&s16), 2);
          } else {
            data.append(reinterpret_cast<const char*>(&v), 4);
          }
        }
      }
      ia["bufferView"] = append(data, 34963);
      prim["extensions"].erase(kDraco);
      if (prim["extensions"].empty()) prim.erase("extensions");
    }
  }
  for (const char* list : {"extensionsUsed", "extensionsRequired"}) {
    if (!g.contains(list)) continue;
    nlohmann::json kept = nlohmann::json::array();
    for (const auto& e : g[list])
      if (e != kDraco) kept.push_back(e);
    if (kept.empty()) {
      g.erase(list);
    } else {
      g[list] = kept;
    }
  }
  // The compressed bytes stay in the buffer (an unused view is an info, not a warning).
  while (bin.size() % 4) bin.push_back('\0');
  g["buffers"][0]["byteLength"] = bin.size();
  std::string text = g.dump();
  while (text.size() % 4) text.push_back(' ');
  auto u32 = [](uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
  const std::string glb = "glTF" + u32(2) + u32(uint32_t(12 + 8 + text.size() + 8 + bin.size())) +
                          u32(uint32_t(text.size())) + "JSON" + text + u32(uint32_t(bin.size())) +
                          std::string("BIN\0", 4) + bin;
  const std::filesystem::path out = path.parent_path() / (path.stem().string() + ".decoded.glb");
  std::ofstream file(out, std::ios::binary | std::ios::trunc);
  file << glb;
  return out;
}

}  // namespace scanrig::testing
