#pragma once
// The one stopwatch: wall time since construction (or the last restart) on the steady clock,
// for the seconds fields of the stages' reports.
//
//   const Stopwatch watch;
//   ...
//   report.seconds = watch.seconds();
#include <chrono>

namespace scanrig {

class Stopwatch {
 public:
  /// Seconds since the start.
  double seconds() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }
  /// Seconds since the start, and starts again from now: one lap of a sequence of timings.
  double lap() {
    const Clock::time_point now = Clock::now();
    const double s = std::chrono::duration<double>(now - start_).count();
    start_ = now;
    return s;
  }

 private:
  using Clock = std::chrono::steady_clock;
  Clock::time_point start_ = Clock::now();
};

}  // namespace scanrig
