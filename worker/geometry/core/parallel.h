#pragma once
// The one way the geometry stages use threads: chunks of work handed out to `threads` threads
// (the caller's included) from a shared counter, so a slow chunk does not hold the others up.
// Threads are started per call: the stages call this a few times per run (map, metrics) or per
// iteration over a few thousand vertices (fit), where starting one thread costs ~50 us.
#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

namespace scanrig {

/// Runs body(chunk) for every chunk in [0, chunks) on up to `threads` threads; returns when all
/// are done. body must be safe to call concurrently for different chunks.
template <class Fn>
void parallel_chunks(int64_t chunks, int threads, Fn&& body) {
  std::atomic<int64_t> next{0};
  auto worker = [&] {
    for (int64_t c = next++; c < chunks; c = next++) body(c);
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads && t < chunks; ++t) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();
}

}  // namespace scanrig
