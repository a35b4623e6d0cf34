#include "animate/gltf_validator.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <utility>

namespace scanrig::testing {

::testing::AssertionResult passes_gltf_validator(const std::filesystem::path& path) {
  const std::string log =
      (std::filesystem::path(::testing::TempDir()) / (path.filename().string() + ".validator.log"))
          .string();
  const std::string cmd = std::string("SCANRIG_GLTF_VALIDATOR_DIR='") + SCANRIG_BINARY_DIR +
                          "/tools/gltf-validator' bash '" + SCANRIG_SOURCE_DIR +
                          "/deploy/gltf-validator.sh' '" + path.string() + "' > '" + log + "' 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream in(log);
  std::stringstream text;
  text << in.rdbuf();
  std::printf("%s", text.str().c_str());
  if (rc != 0) {
    return ::testing::AssertionFailure()
           << "gltf-validator exit status " << rc << " for " << path << ":\n"
           << text.str();
  }
  return ::testing::AssertionSuccess() << text.str();
}

namespace {

// The glb's chunks: (JSON text, binary bytes); both empty if the file is not a glb.
std::pair<std::string, std::string> glb_chunks(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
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

}  // namespace scanrig::testing
