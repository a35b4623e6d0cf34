// libFuzzer entry for the PLY reader (tests/fuzz/README.md). Every input must give a
// value or an error, never a crash, a sanitizer report or a hang.
#include <cstddef>
#include <cstdint>

#include "fuzz/fuzz_support.h"
#include "io/ply_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)scanrig::read_ply(scanrig::fuzz::bytes_of(data, size), scanrig::fuzz::small_limits());
  return 0;
}
