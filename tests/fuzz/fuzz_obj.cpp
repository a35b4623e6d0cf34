// libFuzzer entry for the obj reader: build with -DSCANRIG_FUZZ=ON and clang, then run
//   ./fuzz_obj -max_len=65536 corpus_dir
// Every input must give a value or an error, never a crash, a sanitizer report or a hang.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "io/draco_io.h"
#include "io/obj_io.h"
#include "io/ply_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // Small caps so that a hostile header cannot make a fuzz iteration slow.
  scanrig::IoLimits limits;
  limits.geometry.max_vertices = 1 << 20;
  limits.geometry.max_faces = 1 << 21;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  (void)scanrig::read_obj(bytes, limits);
  return 0;
}
