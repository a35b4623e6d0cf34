#include "core/huge_page_heap.h"

#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <cstring>

namespace scanrig {

HugePageHeapReport back_heap_with_huge_pages(const HugePageHeapSettings& settings) {
  HugePageHeapReport report;
  constexpr int kLargestHeapBlock = 32 << 20;  // glibc's cap on the mmap threshold
  // Large blocks in the heap rather than in mappings of their own (which fault 4 KiB pages and
  // are unmapped at free); every thread in the main arena; nothing trimmed.
  mallopt(M_MMAP_THRESHOLD, kLargestHeapBlock);
  mallopt(M_ARENA_MAX, 1);
  mallopt(M_TRIM_THRESHOLD,
          static_cast<int>(std::min<size_t>(2 * settings.reserve_bytes, size_t{1} << 30)));
  // One growth of the heap by the reserve: a block larger than the free top forces it.
  const auto old_top = reinterpret_cast<uintptr_t>(sbrk(0));
  mallopt(M_TOP_PAD, static_cast<int>(std::min<size_t>(settings.reserve_bytes, size_t{1} << 30)));
  // Volatile: an unused malloc/free pair is removed by the compiler.
  void* volatile probe = std::malloc(size_t{1} << 20);
  mallopt(M_TOP_PAD, 128 << 10);  // glibc's default again for any later growth
  const auto new_top = reinterpret_cast<uintptr_t>(sbrk(0));
  // The whole growth (brk moves in whole pages); the kernel backs its aligned 2 MiB extents.
  const uintptr_t begin = old_top, end = new_top;
  if (end > begin && madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE) == 0) {
    report.advised = true;
    report.advised_bytes = end - begin;
  } else {
    report.message = end > begin ? std::string("madvise: ") + std::strerror(errno)
                                 : "the heap did not grow by the reserve";
  }
  std::free(probe);
  return report;
}

}  // namespace scanrig
