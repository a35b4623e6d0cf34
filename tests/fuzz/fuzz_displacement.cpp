// libFuzzer entry for a displacement image (PNG or EXR, through OpenImageIO) as `scanrig
// animate` and the reconstruction read an edited map back (tests/fuzz/README.md). The first
// byte picks the extension the reader sees.
#include <cstddef>
#include <cstdint>

#include "fuzz/fuzz_support.h"
#include "map/image_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const std::string path = scanrig::fuzz::scratch_file(scanrig::fuzz::bytes_of(data + 1, size - 1),
                                                       data[0] % 2 ? ".exr" : ".png");
  (void)scanrig::read_displacement_image(path);
  return 0;
}
