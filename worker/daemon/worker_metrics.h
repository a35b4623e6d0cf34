#pragma once
// The worker's /metrics (docs/architecture.md, "Metrics"): what this worker process did since
// it started, and StageTimer, which times the pipeline's stages from the runner's progress
// events for both the worker's histogram and the front end's (CompleteRequest.stage_durations).
//
//   MetricsRegistry registry;
//   WorkerMetrics metrics(registry);
//   StageTimer stages;
//   stages.on_progress("fit", steady_clock::now());     // every progress event
//   auto durations = stages.finish(steady_clock::now()); // the run ended: every stage's time
//   metrics.observe_stages(durations);
#include <chrono>
#include <string>
#include <utility>
#include <vector>

#include "telemetry/metrics.h"

namespace scanrig::worker {

/// (stage name, seconds), in the order the stages ran.
using StageDurations = std::vector<std::pair<std::string, double>>;

/// A stage lasts from its first progress event to the first event of the next stage (or the
/// end of the run). A stage named again after another one adds to its earlier time.
class StageTimer {
 public:
  using Clock = std::chrono::steady_clock;
  void on_progress(const std::string& stage, Clock::time_point now);
  /// Closes the stage in progress at `now` and returns every stage's time.
  StageDurations finish(Clock::time_point now);

 private:
  StageDurations done_;
  std::string current_;
  Clock::time_point since_{};
};

struct WorkerMetrics {
  explicit WorkerMetrics(telemetry::MetricsRegistry& registry);

  void observe_stages(const StageDurations& durations);

  /// Attempts this worker ended, by outcome: succeeded (Complete accepted), failed (Fail sent),
  /// abandoned (cancelled, lease lost, or the worker stopping, so nothing was reported).
  telemetry::CounterFamily& attempts;
  telemetry::HistogramFamily& attempt_seconds;  ///< lease to Complete/Fail, every outcome
  telemetry::HistogramFamily& stage_seconds;    ///< stages of succeeded attempts
  telemetry::GaugeFamily& busy;                 ///< 1 while an attempt runs
  telemetry::CounterFamily& fetched_bytes;      ///< scan bytes received (FetchInput)
  telemetry::CounterFamily& uploaded_bytes;     ///< artifact bytes sent (UploadArtifact)
};

}  // namespace scanrig::worker
