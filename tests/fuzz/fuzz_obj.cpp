// libFuzzer entry for the OBJ reader (tests/fuzz/README.md). Every input must give a
// value or an error, never a crash, a sanitizer report or a hang.
#include <cstddef>
#include <cstdint>

#include "fuzz/fuzz_support.h"
#include "io/obj_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)scanrig::read_obj(scanrig::fuzz::bytes_of(data, size), scanrig::fuzz::small_limits());
  return 0;
}
