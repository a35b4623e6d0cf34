#include "proto/contract/level_report.h"

// g++ 12 reports a false -Wrestrict on std::string concatenation at -O3 (GCC PR 105651).
#pragma GCC diagnostic ignored "-Wrestrict"

#include <cctype>
#include <cstdlib>
#include <limits>
#include <nlohmann/json.hpp>

namespace scanrig::service {
namespace {

using nlohmann::json;

// Numeric leaves of `v` as figures, nested keys joined with '.'.
void flatten(const json& v, const std::string& prefix, std::map<std::string, double>* out) {
  if (v.is_number()) {
    (*out)[prefix] = v.get<double>();
  } else if (v.is_object()) {
    for (const auto& [k, x] : v.items()) flatten(x, prefix.empty() ? k : prefix + "." + k, out);
  }
}

}  // namespace

double LevelReportRow::figure(std::string_view key) const {
  const auto it = metrics.find(std::string(key));
  return it == metrics.end() ? std::numeric_limits<double>::quiet_NaN() : it->second;
}

std::vector<LevelReportRow> level_rows_from_report_json(std::string_view report_json) {
  const json j = json::parse(report_json.begin(), report_json.end(), nullptr, false);
  if (!j.is_object() || !j.contains("levels")) return {};
  return level_rows_from_json(j["levels"]);
}

std::vector<LevelReportRow> level_rows_from_json(const json& levels) {
  std::vector<LevelReportRow> rows;
  if (!levels.is_array()) return rows;
  int index = 0;
  for (const json& r : levels) {
    if (!r.is_object()) continue;
    LevelReportRow row;
    row.level = index;
    if (r.contains("level") && r["level"].is_number_integer()) {
      row.level = r["level"].get<int>();
    } else if (r.contains("level") && r["level"].is_string()) {
      row.name = r["level"].get<std::string>();
      row.level = row.name.size() > 1 && row.name[0] == 'L' &&
                          std::isdigit(static_cast<unsigned char>(row.name[1]))
                      ? std::atoi(row.name.c_str() + 1)
                      : -1;
    }
    if (row.name.empty()) row.name = "L" + std::to_string(row.level);
    for (const auto& [k, v] : r.items()) {
      if (k == "level") continue;
      flatten(v, k == "metrics" ? "" : k, &row.metrics);
    }
    rows.push_back(std::move(row));
    ++index;
  }
  return rows;
}

}  // namespace scanrig::service
