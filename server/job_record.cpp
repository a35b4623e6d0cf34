#include "server/job_record.h"

#include <chrono>
#include <nlohmann/json.hpp>

#include "server/clock.h"
#include "server/job_record_json.h"

namespace scanrig::service {

std::string_view state_name(JobState s) {
  switch (s) {
    case JobState::kUnspecified:
      return "UNSPECIFIED";
    case JobState::kQueued:
      return "QUEUED";
    case JobState::kRunning:
      return "RUNNING";
    case JobState::kSucceeded:
      return "SUCCEEDED";
    case JobState::kFailed:
      return "FAILED";
    case JobState::kCancelled:
      return "CANCELLED";
  }
  return "UNKNOWN";
}

int64_t SystemClock::now_ms() const {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string artifacts_to_json(const std::vector<ArtifactRecord>& artifacts) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& a : artifacts) {
    out.push_back({{"name", a.name}, {"size", a.size}, {"sha256", a.digest.value()}});
  }
  return out.dump();
}

std::vector<ArtifactRecord> artifacts_from_json(const std::string& text) {
  std::vector<ArtifactRecord> out;
  const auto j = nlohmann::json::parse(text, nullptr, false);
  if (!j.is_array()) return out;
  for (const auto& a : j) {
    out.push_back(
        {a.value("name", ""), a.value("size", int64_t{0}), BlobDigest(a.value("sha256", ""))});
  }
  return out;
}

std::string levels_to_json(const std::vector<LevelRecord>& levels) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& l : levels)
    out.push_back({{"level", l.level}, {"name", l.name}, {"metrics", l.metrics}});
  return out.dump();
}

std::vector<LevelRecord> levels_from_json(const std::string& text) {
  std::vector<LevelRecord> out;
  const auto j = nlohmann::json::parse(text, nullptr, false);
  if (!j.is_array()) return out;
  for (const auto& l : j) {
    LevelRecord r;
    r.level = l.value("level", 0);
    r.name = l.value("name", "");
    if (l.contains("metrics") && l["metrics"].is_object()) {
      for (const auto& [k, v] : l["metrics"].items()) {
        if (v.is_number()) r.metrics[k] = v.get<double>();
      }
    }
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace scanrig::service
