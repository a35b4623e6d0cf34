// libFuzzer entry for a user template (NAME.glb + NAME.template.json, model/TEMPLATE_FORMAT.md)
// as load_template reads one from a path (tests/fuzz/README.md). The input is split in two:
// the first two bytes (little-endian) give the sidecar's length, the sidecar follows, and the
// rest is the glb.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "fuzz/fuzz_support.h"
#include "model/template.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 2) return 0;
  const size_t sidecar = std::min<size_t>(size - 2, data[0] | (size_t{data[1]} << 8));
  static const std::string dir = [] {
    const std::string d = scanrig::fuzz::scratch_prefix() + "_template";
    std::filesystem::create_directories(d);
    return d;
  }();
  std::ofstream(dir + "/t.template.json", std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data + 2), static_cast<std::streamsize>(sidecar));
  std::ofstream(dir + "/t.glb", std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data + 2 + sidecar),
             static_cast<std::streamsize>(size - 2 - sidecar));
  (void)scanrig::read_template(dir, "t");
  return 0;
}
