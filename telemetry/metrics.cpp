#include "telemetry/metrics.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace scanrig::telemetry {
namespace {

bool valid_name(const std::string& name, bool allow_colon) {
  if (name.empty()) return false;
  for (size_t i = 0; i < name.size(); ++i) {
    const char c = name[i];
    const bool alpha = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_';
    const bool digit = c >= '0' && c <= '9';
    if (!(alpha || (allow_colon && c == ':') || (i > 0 && digit))) return false;
  }
  return true;
}

// Prometheus floats: integers without a fraction, +Inf / -Inf / NaN by name, otherwise enough
// digits to round-trip.
std::string number(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  char buf[40];
  if (v == std::floor(v) && std::fabs(v) < 1e15) {
    std::snprintf(buf, sizeof buf, "%.0f", v);
    return buf;
  }
  for (int digits = 1; digits <= 17; ++digits) {  // the shortest that reads back exactly
    std::snprintf(buf, sizeof buf, "%.*g", digits, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

// Label values escape backslash, quote and newline; help text backslash and newline.
std::string escape(const std::string& v, bool quote) {
  std::string out;
  for (char c : v) {
    if (c == '\\' || (quote && c == '"')) {
      out.push_back('\\');
      out.push_back(c);
    } else if (c == '\n') {
      out += "\\n";
    } else {
      out.push_back(c);
    }
  }
  return out;
}

// {a="x",b="y"} with `extra` (le="0.5") last; "" when there are no labels at all.
std::string label_block(const std::vector<std::string>& names, const LabelValues& values,
                        const std::string& extra = "") {
  std::string out;
  for (size_t i = 0; i < names.size(); ++i) {
    if (!out.empty()) out += ",";
    out += names[i] + "=\"" + escape(values[i], /*quote=*/true) + "\"";
  }
  if (!extra.empty()) out += (out.empty() ? "" : ",") + extra;
  return out.empty() ? "" : "{" + out + "}";
}

// A family declared wrongly is a bug in the code that declares it, at start-up.
[[noreturn]] void declaration_error(const std::string& what) {
  std::fprintf(stderr, "metrics: %s\n", what.c_str());
  std::abort();
}

bool arity_ok(const LabelValues& labels, size_t expected) {
  assert(labels.size() == expected && "label values do not match the family's label names");
  return labels.size() == expected;
}

}  // namespace

const std::vector<double> kLatencyBucketsSeconds = {
    0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60};
const std::vector<double> kStageBucketsSeconds = {0.01, 0.05, 0.1, 0.25, 0.5, 1,   2.5,  5,
                                                  10,   30,   60,  120,  300, 600, 1800, 7200};

void ValueSeries::store(const LabelValues& labels, double value, bool add) {
  if (!arity_ok(labels, labels_)) return;
  std::lock_guard lock(mutex_);
  double& v = series_[labels];
  v = add ? v + value : value;
}

void CounterFamily::add(const LabelValues& labels, double amount) {
  if (amount >= 0) store(labels, amount, /*add=*/true);
}

void CounterFamily::set(const LabelValues& labels, double total) {
  store(labels, total, /*add=*/false);
}

void GaugeFamily::set(const LabelValues& labels, double value) {
  store(labels, value, /*add=*/false);
}

void GaugeFamily::add(const LabelValues& labels, double amount) {
  store(labels, amount, /*add=*/true);
}

void HistogramFamily::observe(const LabelValues& labels, double value) {
  if (!arity_ok(labels, labels_) || std::isnan(value)) return;
  // The first bucket whose upper bound holds the value; past every bound: the +Inf bucket.
  const size_t bucket = static_cast<size_t>(
      std::lower_bound(bounds_.begin(), bounds_.end(), value) - bounds_.begin());
  std::lock_guard lock(mutex_);
  Series& s = series_[labels];
  if (s.counts.empty()) s.counts.assign(bounds_.size() + 1, 0);
  ++s.counts[bucket];
  s.sum += value;
  ++s.count;
}

MetricsRegistry::Family& MetricsRegistry::declare(const std::string& name, const std::string& help,
                                                  const char* type,
                                                  std::vector<std::string> label_names) {
  if (!valid_name(name, /*allow_colon=*/true)) {
    declaration_error("metric name '" + name + "' is not a Prometheus name");
  }
  for (const auto& l : label_names) {
    if (!valid_name(l, /*allow_colon=*/false) || l == "le" || l.rfind("__", 0) == 0) {
      declaration_error("label '" + l + "' of " + name + " is not allowed");
    }
  }
  std::lock_guard lock(mutex_);
  for (const auto& f : families_) {
    if (f->name == name) declaration_error("metric " + name + " declared twice");
  }
  auto family = std::make_unique<Family>();
  family->name = name;
  family->help = help;
  family->type = type;
  family->label_names = std::move(label_names);
  families_.push_back(std::move(family));
  return *families_.back();
}

CounterFamily& MetricsRegistry::counter(const std::string& name, const std::string& help,
                                        std::vector<std::string> label_names) {
  Family& f = declare(name, help, "counter", std::move(label_names));
  f.counter.reset(new CounterFamily(mutex_, f.label_names.size()));
  return *f.counter;
}

GaugeFamily& MetricsRegistry::gauge(const std::string& name, const std::string& help,
                                    std::vector<std::string> label_names) {
  Family& f = declare(name, help, "gauge", std::move(label_names));
  f.gauge.reset(new GaugeFamily(mutex_, f.label_names.size()));
  return *f.gauge;
}

HistogramFamily& MetricsRegistry::histogram(const std::string& name, const std::string& help,
                                            std::vector<std::string> label_names,
                                            std::vector<double> bounds) {
  if (bounds.empty() || !std::is_sorted(bounds.begin(), bounds.end()) ||
      std::adjacent_find(bounds.begin(), bounds.end()) != bounds.end()) {
    declaration_error("histogram " + name + ": bounds must be strictly ascending");
  }
  Family& f = declare(name, help, "histogram", std::move(label_names));
  f.histogram.reset(new HistogramFamily(mutex_, f.label_names.size(), std::move(bounds)));
  return *f.histogram;
}

void MetricsRegistry::on_scrape(std::function<void()> refresh) {
  std::lock_guard lock(refresh_mutex_);
  refreshers_.push_back(std::move(refresh));
}

std::string MetricsRegistry::render() {
  {
    // Serialised: two scrapes at once refresh one after the other, not into each other.
    std::lock_guard lock(refresh_mutex_);
    for (const auto& refresh : refreshers_) refresh();
  }
  std::lock_guard lock(mutex_);
  std::string out;
  for (const auto& f : families_) {
    out += "# HELP " + f->name + " " + escape(f->help, /*quote=*/false) + "\n";
    out += "# TYPE " + f->name + " " + f->type + "\n";
    const auto plain = [&](const std::map<LabelValues, double>& series) {
      for (const auto& [labels, value] : series) {
        out += f->name + label_block(f->label_names, labels) + " " + number(value) + "\n";
      }
    };
    if (f->counter) plain(f->counter->series_);
    if (f->gauge) plain(f->gauge->series_);
    if (f->histogram) {
      const std::vector<double>& bounds = f->histogram->bounds_;
      for (const auto& [labels, s] : f->histogram->series_) {
        uint64_t cumulative = 0;
        for (size_t b = 0; b <= bounds.size(); ++b) {
          cumulative += s.counts[b];
          const std::string le = b < bounds.size() ? number(bounds[b]) : "+Inf";
          out += f->name + "_bucket" + label_block(f->label_names, labels, "le=\"" + le + "\"") +
                 " " + std::to_string(cumulative) + "\n";
        }
        out += f->name + "_sum" + label_block(f->label_names, labels) + " " + number(s.sum) + "\n";
        out += f->name + "_count" + label_block(f->label_names, labels) + " " +
               std::to_string(s.count) + "\n";
      }
    }
  }
  return out;
}

}  // namespace scanrig::telemetry
