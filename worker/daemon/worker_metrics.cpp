#include "worker/daemon/worker_metrics.h"

#include <algorithm>

namespace scanrig::worker {

void StageTimer::on_progress(const std::string& stage, Clock::time_point now) {
  if (stage == current_) return;
  if (!current_.empty()) {
    const double seconds = std::chrono::duration<double>(now - since_).count();
    auto it = std::find_if(done_.begin(), done_.end(),
                           [&](const auto& entry) { return entry.first == current_; });
    if (it == done_.end()) {
      done_.emplace_back(current_, seconds);
    } else {
      it->second += seconds;
    }
  }
  current_ = stage;
  since_ = now;
}

StageDurations StageTimer::finish(Clock::time_point now) {
  on_progress("", now);
  return done_;
}

WorkerMetrics::WorkerMetrics(telemetry::MetricsRegistry& registry)
    : attempts(registry.counter("scanrig_worker_attempts_total",
                                "Attempts this worker ended, by outcome: succeeded, failed, "
                                "abandoned (cancelled, lease lost or worker stopping)",
                                {"outcome"})),
      attempt_seconds(registry.histogram("scanrig_worker_attempt_duration_seconds",
                                         "One attempt from its lease to its Complete or Fail", {},
                                         telemetry::kStageBucketsSeconds)),
      stage_seconds(registry.histogram("scanrig_worker_stage_duration_seconds",
                                       "Duration of each pipeline stage of this worker's "
                                       "succeeded attempts, from the runner's progress events",
                                       {"stage"}, telemetry::kStageBucketsSeconds)),
      busy(registry.gauge("scanrig_worker_busy", "1 while this worker runs an attempt")),
      fetched_bytes(registry.counter("scanrig_worker_fetched_bytes_total",
                                     "Scan bytes this worker received")),
      uploaded_bytes(registry.counter("scanrig_worker_uploaded_bytes_total",
                                      "Artifact bytes this worker sent")) {
  for (const char* outcome : {"succeeded", "failed", "abandoned"}) attempts.add({outcome}, 0);
  busy.set({}, 0);
  fetched_bytes.add({}, 0);
  uploaded_bytes.add({}, 0);
}

void WorkerMetrics::observe_stages(const StageDurations& durations) {
  for (const auto& [stage, seconds] : durations) stage_seconds.observe({stage}, seconds);
}

}  // namespace scanrig::worker
