#pragma once
// LevelReportRow <-> scanrig.v1.LevelReport: the one mapping of the per-level table to and
// from the wire (the worker's CompleteRequest, the API's Job.levels).
#include "proto/contract/level_report.h"
#include "scanrig/v1/job.pb.h"

namespace scanrig::service {

void to_proto(const LevelReportRow& row, scanrig::v1::LevelReport* out);
LevelReportRow from_proto(const scanrig::v1::LevelReport& level);

}  // namespace scanrig::service
