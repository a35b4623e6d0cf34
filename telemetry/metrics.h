#pragma once
// Metrics in the Prometheus text exposition format (version 0.0.4), for the front end's and the
// worker's /metrics endpoints (telemetry/metrics_server.h). Plain C++: no HTTP, no gRPC.
//
//   MetricsRegistry registry;
//   CounterFamily& uploads = registry.counter("scanrig_upload_bytes_total",
//                                             "Bytes received in uploads", {"kind"});
//   HistogramFamily& rpc = registry.histogram("scanrig_rpc_duration_seconds",
//                                             "Server-side RPC duration", {"method"},
//                                             kLatencyBucketsSeconds);
//   uploads.add({"scan"}, 4096);
//   rpc.observe({"/scanrig.v1.JobService/GetJob"}, 0.0012);
//   registry.on_scrape([&] { depth.set({}, count_queued()); });  // gauges read at scrape time
//   std::string text = registry.render();
//
// Thread-safe. A family is declared once (name, help, label names); each distinct list of label
// values is a series of it, made on first use. Label values must come in the family's number
// (a programmer error: asserted, and the sample dropped in a release build).
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace scanrig::telemetry {

/// Label values in the order of the family's label names.
using LabelValues = std::vector<std::string>;

/// Upper bounds (seconds) for the latency of one RPC: 0.5 ms to 60 s.
extern const std::vector<double> kLatencyBucketsSeconds;
/// Upper bounds (seconds) for a pipeline stage: 10 ms to 2 h.
extern const std::vector<double> kStageBucketsSeconds;

class MetricsRegistry;

/// The series of a counter or a gauge family: one value per list of label values.
class ValueSeries {
 protected:
  ValueSeries(std::mutex& mutex, size_t labels) : mutex_(mutex), labels_(labels) {}
  /// Sets the value, or adds to it.
  void store(const LabelValues& labels, double value, bool add);
  std::mutex& mutex_;
  size_t labels_;
  std::map<LabelValues, double> series_;
};

/// Monotonic totals.
class CounterFamily : private ValueSeries {
 public:
  /// Adds `amount` (>= 0; a negative amount is ignored: a counter never goes down).
  void add(const LabelValues& labels, double amount = 1);
  /// Sets the total of a counter kept elsewhere (a snapshot of monotonic figures at scrape
  /// time); never lower it.
  void set(const LabelValues& labels, double total);

 private:
  friend class MetricsRegistry;
  using ValueSeries::ValueSeries;
};

/// Values that go up and down (queue depth, jobs by state).
class GaugeFamily : private ValueSeries {
 public:
  void set(const LabelValues& labels, double value);
  void add(const LabelValues& labels, double amount);

 private:
  friend class MetricsRegistry;
  using ValueSeries::ValueSeries;
};

/// Distributions over fixed buckets (cumulative when rendered, with _sum and _count).
class HistogramFamily {
 public:
  void observe(const LabelValues& labels, double value);

 private:
  friend class MetricsRegistry;
  struct Series {
    std::vector<uint64_t> counts;  ///< per bucket, not cumulative; last = +Inf
    double sum = 0;
    uint64_t count = 0;
  };
  HistogramFamily(std::mutex& mutex, size_t labels, std::vector<double> bounds)
      : mutex_(mutex), labels_(labels), bounds_(std::move(bounds)) {}
  std::mutex& mutex_;
  size_t labels_;
  std::vector<double> bounds_;
  std::map<LabelValues, Series> series_;
};

class MetricsRegistry {
 public:
  MetricsRegistry() = default;
  MetricsRegistry(const MetricsRegistry&) = delete;
  MetricsRegistry& operator=(const MetricsRegistry&) = delete;

  /// Declares a family. The name and label names must match [a-zA-Z_:][a-zA-Z0-9_:]* (labels
  /// without ':'), the name must be new, histogram bounds ascending: a programmer error
  /// otherwise (the process aborts with a message at start-up, never at scrape time).
  CounterFamily& counter(const std::string& name, const std::string& help,
                         std::vector<std::string> label_names = {});
  GaugeFamily& gauge(const std::string& name, const std::string& help,
                     std::vector<std::string> label_names = {});
  HistogramFamily& histogram(const std::string& name, const std::string& help,
                             std::vector<std::string> label_names, std::vector<double> bounds);

  /// Runs before every render(), outside the registry's lock: where gauges that are read from
  /// elsewhere (the job store) are refreshed.
  void on_scrape(std::function<void()> refresh);

  /// Every family, in declaration order, as Prometheus text.
  std::string render();

 private:
  struct Family {
    std::string name, help, type;
    std::vector<std::string> label_names;
    std::unique_ptr<CounterFamily> counter;
    std::unique_ptr<GaugeFamily> gauge;
    std::unique_ptr<HistogramFamily> histogram;
  };
  Family& declare(const std::string& name, const std::string& help, const char* type,
                  std::vector<std::string> label_names);

  std::mutex mutex_;          // every family's series
  std::mutex refresh_mutex_;  // on_scrape registrations
  std::vector<std::unique_ptr<Family>> families_;
  std::vector<std::function<void()>> refreshers_;
};

}  // namespace scanrig::telemetry
