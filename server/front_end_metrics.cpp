#include "server/front_end_metrics.h"

#include <cmath>

namespace scanrig::service {
namespace {

using telemetry::MetricsRegistry;

bool valid_stage_name(const std::string& name) {
  if (name.empty() || name.size() > 32) return false;
  for (char c : name) {
    if (!((c >= 'a' && c <= 'z') || c == '_')) return false;
  }
  return true;
}

}  // namespace

FrontEndMetrics::FrontEndMetrics(MetricsRegistry& registry, JobStore& store, const JobQueue& queue,
                                 const Clock& clock)
    : upload_bytes(registry.counter("scanrig_upload_bytes_total",
                                    "Bytes received in uploads (scans and artifacts), stored or "
                                    "not",
                                    {"kind"})),
      store_(store),
      queue_(queue),
      clock_(clock),
      stage_seconds_(registry.histogram(
          "scanrig_stage_duration_seconds",
          "Duration of each pipeline stage of the attempts completed through this front end, as "
          "their workers reported them",
          {"stage"}, telemetry::kStageBucketsSeconds)),
      jobs_(registry.gauge("scanrig_jobs",
                           "Jobs in the job store by state (the whole store: every front end "
                           "sharing it shows the same)",
                           {"state"})),
      queue_depth_(registry.gauge("scanrig_queue_depth",
                                  "QUEUED jobs a worker could lease now (not in a retry backoff)")),
      store_up_(registry.gauge("scanrig_job_store_up",
                               "1 when the job store answered this scrape's count, else 0")),
      submitted_(
          registry.counter("scanrig_jobs_submitted_total", "Jobs created through this front end")),
      deduplicated_(
          registry.counter("scanrig_submits_deduplicated_total",
                           "Submits answered with the job their idempotency key already named")),
      attempts_started_(registry.counter("scanrig_attempts_started_total",
                                         "Attempts started (leases granted) by this front end")),
      attempts_ended_(registry.counter(
          "scanrig_attempts_ended_total",
          "Attempts ended through this front end: succeeded, retried (queued again after a "
          "failure or an expired lease) or failed (the job FAILED)",
          {"outcome"})),
      lease_expiries_(registry.counter(
          "scanrig_lease_expiries_total",
          "Expired leases this front end's sweeps ended (each is ended by one front end only)")),
      lease_rescues_(registry.counter(
          "scanrig_lease_rescues_total",
          "Expired leases whose job this front end queued for another attempt (the others "
          "were the job's last attempt: FAILED)")),
      cancelled_(registry.counter("scanrig_jobs_cancelled_total",
                                  "Jobs cancelled through this front end")) {
  for (const char* kind : {"scan", "artifact"}) upload_bytes.add({kind}, 0);
  registry.on_scrape([this] { refresh(); });
}

void FrontEndMetrics::observe_stages(const std::vector<std::pair<std::string, double>>& durations) {
  size_t taken = 0;
  for (const auto& [stage, seconds] : durations) {
    if (taken == 16) break;
    if (!valid_stage_name(stage) || !std::isfinite(seconds) || seconds < 0) continue;
    stage_seconds_.observe({stage}, seconds);
    ++taken;
  }
}

void FrontEndMetrics::refresh() {
  const StatusOr<JobCounts> counts = store_.job_counts(clock_.now_ms());
  store_up_.set({}, counts.ok() ? 1 : 0);
  if (counts.ok()) {
    // Every state, zeros included: a state's series must not vanish when it empties.
    for (JobState s : {JobState::kQueued, JobState::kRunning, JobState::kSucceeded,
                       JobState::kFailed, JobState::kCancelled}) {
      const auto it = counts->by_state.find(s);
      jobs_.set({std::string(state_name(s))},
                it == counts->by_state.end() ? 0 : static_cast<double>(it->second));
    }
    queue_depth_.set({}, static_cast<double>(counts->eligible));
  }
  const QueueCounters n = queue_.counters();
  const auto d = [](uint64_t v) { return static_cast<double>(v); };
  submitted_.set({}, d(n.submitted));
  deduplicated_.set({}, d(n.deduplicated));
  attempts_started_.set({}, d(n.leases));
  attempts_ended_.set({"succeeded"}, d(n.succeeded));
  attempts_ended_.set({"retried"}, d(n.failed_retried));
  attempts_ended_.set({"failed"}, d(n.failed_final));
  lease_expiries_.set({}, d(n.lease_expiries));
  lease_rescues_.set({}, d(n.lease_rescues));
  cancelled_.set({}, d(n.cancelled));
}

}  // namespace scanrig::service
