#pragma once
// Transparent huge pages for a short process's heap. Every first touch of a 4 KiB page is a
// page fault, and on the virtual machines this project runs on one costs about 12 us: a
// `scanrig fit` of a 70k-point scan touches about 20 MB (5,000 faults, a quarter of its CPU
// time). A 2 MiB page costs one fault. The kernel gives huge pages to a region advised with
// MADV_HUGEPAGE (transparent_hugepage "madvise", a common default); malloc does not advise its
// heap unless told by an environment variable (GLIBC_TUNABLES glibc.malloc.hugetlb=1), so this
// does it from inside the process: blocks up to 32 MiB come from the main heap, all threads
// allocate there, the heap is grown by `reserve_bytes` at once and that range advised. The
// reserve is address space only: memory counts when touched (in 2 MiB steps).
//
//   const HugePageHeapReport heap = back_heap_with_huge_pages({});  // first thing in main
//   spdlog::debug("heap: {} MiB advised ({})", heap.advised_bytes >> 20, heap.message);
#include <cstddef>
#include <string>

namespace scanrig {

struct HugePageHeapSettings {
  /// Heap grown and advised at once, bytes. Larger covers more of a big job's allocations but
  /// also keeps more of them in the heap rather than returned to the system at free (a long
  /// process should not call this at all: freed blocks inside the reserve stay resident).
  size_t reserve_bytes = size_t{64} << 20;
};

struct HugePageHeapReport {
  bool advised = false;      ///< the kernel accepted MADV_HUGEPAGE for the reserve
  size_t advised_bytes = 0;  ///< length of the advised range
  std::string message;       ///< why not, when not
};

/// Grows the main heap by settings.reserve_bytes and advises it for huge pages (see above).
/// Never fails the caller: a kernel without transparent huge pages leaves a report saying so
/// and the heap as malloc's default would have it, apart from the mallopt settings.
HugePageHeapReport back_heap_with_huge_pages(const HugePageHeapSettings& settings);

}  // namespace scanrig
