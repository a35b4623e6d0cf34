#pragma once
// Time for the queue, injectable so tests of leases and backoff do not sleep.
//
//   SystemClock clock;              // production
//   ManualClock fake(1000);         // tests: fake.advance_ms(5000) expires a 5 s lease
//   JobQueue queue(store, fake, settings);
#include <atomic>
#include <cstdint>

namespace scanrig::service {

class Clock {
 public:
  virtual ~Clock() = default;
  /// Milliseconds since the Unix epoch.
  virtual int64_t now_ms() const = 0;
};

/// Wall-clock time (CLOCK_REALTIME): lease expiries are stored and compared across restarts.
class SystemClock final : public Clock {
 public:
  int64_t now_ms() const override;
};

/// A clock that moves only when told to. Thread-safe.
class ManualClock final : public Clock {
 public:
  explicit ManualClock(int64_t start_ms = 1'700'000'000'000) : now_(start_ms) {}
  int64_t now_ms() const override { return now_.load(); }
  void advance_ms(int64_t ms) { now_.fetch_add(ms); }

 private:
  std::atomic<int64_t> now_;
};

}  // namespace scanrig::service
