#pragma once
// What the front end's /metrics endpoint shows (docs/architecture.md, "Metrics"), over a
// telemetry::MetricsRegistry. The store's figures (jobs by state, queue depth) are read at
// scrape time and are the same on every front end sharing a database; the counters are this
// front end's since it started (sum them over front ends).
//
//   MetricsRegistry registry;
//   FrontEndMetrics metrics(registry, store, queue, clock);
//   metrics.upload_bytes.add({"scan"}, chunk.size());           // in the upload handlers
//   metrics.observe_stages(complete_request_durations);         // on an accepted Complete
#include <string>
#include <utility>
#include <vector>

#include "server/clock.h"
#include "server/job_queue.h"
#include "server/job_store.h"
#include "telemetry/metrics.h"

namespace scanrig::service {

class FrontEndMetrics {
 public:
  FrontEndMetrics(telemetry::MetricsRegistry& registry, JobStore& store, const JobQueue& queue,
                  const Clock& clock);

  /// Bytes received in uploads, by kind ("scan": SubmitJob, "artifact": UploadArtifact).
  telemetry::CounterFamily& upload_bytes;

  /// The stage durations of an accepted Complete (stage name, seconds). Names that are not
  /// 1-32 characters of a-z and _, negative or non-finite times, and entries past the 16th are
  /// dropped: a worker cannot grow the label set without bound.
  void observe_stages(const std::vector<std::pair<std::string, double>>& durations);

 private:
  void refresh();

  JobStore& store_;
  const JobQueue& queue_;
  const Clock& clock_;
  telemetry::HistogramFamily& stage_seconds_;
  telemetry::GaugeFamily& jobs_;
  telemetry::GaugeFamily& queue_depth_;
  telemetry::GaugeFamily& store_up_;
  telemetry::CounterFamily& submitted_;
  telemetry::CounterFamily& deduplicated_;
  telemetry::CounterFamily& attempts_started_;
  telemetry::CounterFamily& attempts_ended_;
  telemetry::CounterFamily& lease_expiries_;
  telemetry::CounterFamily& lease_rescues_;
  telemetry::CounterFamily& cancelled_;
};

}  // namespace scanrig::service
