// back_heap_with_huge_pages changes malloc's settings for the whole process: a test binary of
// its own.
#include "core/huge_page_heap.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

namespace scanrig {
namespace {

// The transparent_hugepage mode in brackets ("always", "madvise" or "never"), empty if the
// kernel has none.
std::string thp_mode() {
  std::ifstream in("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string line;
  std::getline(in, line);
  const size_t open = line.find('['), close = line.find(']');
  return open == std::string::npos || close == std::string::npos
             ? ""
             : line.substr(open + 1, close - open - 1);
}

// Bytes of this process's mappings whose VmFlags carry "hg" (MADV_HUGEPAGE): the largest one,
// and the one holding `p` (0 if none).
struct AdvisedMappings {
  size_t largest = 0;
  size_t holding = 0;
};
AdvisedMappings advised_mappings(const void* p) {
  std::ifstream in("/proc/self/smaps");
  std::string line;
  AdvisedMappings out;
  uintptr_t begin = 0, end = 0;
  const auto at = reinterpret_cast<uintptr_t>(p);
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    if (std::isxdigit(static_cast<unsigned char>(line[0])) && line.find('-') != std::string::npos &&
        line.find(':') > line.find('-')) {
      char dash = 0;
      std::istringstream(line) >> std::hex >> begin >> dash >> end;
    } else if (line.rfind("VmFlags:", 0) == 0 && line.find(" hg") != std::string::npos) {
      out.largest = std::max(out.largest, static_cast<size_t>(end - begin));
      if (at >= begin && at < end) out.holding = end - begin;
    }
  }
  return out;
}

TEST(HugePageHeap, TheReserveIsAdvisedAndLaterBlocksComeFromIt) {
  const std::string mode = thp_mode();
  HugePageHeapSettings settings;
  settings.reserve_bytes = size_t{32} << 20;
  const HugePageHeapReport report = back_heap_with_huge_pages(settings);
  if (mode.empty() || mode == "never") {
    EXPECT_FALSE(report.advised);
    EXPECT_FALSE(report.message.empty());
    GTEST_SKIP() << "no transparent huge pages on this kernel (" << report.message << ")";
  }
  ASSERT_TRUE(report.advised) << report.message;
  // The reserve plus the probe block that grew the heap (1 MiB) and malloc's rounding.
  EXPECT_GE(report.advised_bytes, settings.reserve_bytes);
  EXPECT_LE(report.advised_bytes, settings.reserve_bytes + (size_t{2} << 20));
  // A 4 MB block (above glibc's default mmap threshold of 128 KiB) is carved from the advised
  // heap now, not mapped on its own (it may start in the heap below the reserve; it ends in it).
  constexpr size_t kBlock = size_t{4} << 20;
  void* volatile block = std::malloc(kBlock);
  ASSERT_NE(block, nullptr);
  const AdvisedMappings advised = advised_mappings(static_cast<char*>(block) + kBlock - 1);
  EXPECT_GE(advised.largest, report.advised_bytes);
  EXPECT_GE(advised.holding, report.advised_bytes);
  std::free(block);
}

}  // namespace
}  // namespace scanrig
