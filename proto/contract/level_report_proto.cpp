#include "proto/contract/level_report_proto.h"

namespace scanrig::service {

void to_proto(const LevelReportRow& row, scanrig::v1::LevelReport* out) {
  out->Clear();
  out->set_level(row.level);
  out->set_name(row.name);
  for (const auto& [k, v] : row.metrics) (*out->mutable_metrics())[k] = v;
}

LevelReportRow from_proto(const scanrig::v1::LevelReport& level) {
  LevelReportRow row;
  row.level = level.level();
  // A name is at most a few characters ("adaptive"); a hostile peer's is cut.
  row.name = level.name().substr(0, 64);
  for (const auto& [k, v] : level.metrics()) row.metrics[k.substr(0, 128)] = v;
  return row;
}

}  // namespace scanrig::service
