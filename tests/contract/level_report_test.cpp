#include <gtest/gtest.h>

#include <cmath>

#include "proto/contract/job_contract.h"
#include "proto/contract/level_report.h"
#include "proto/contract/level_report_proto.h"

namespace scanrig::service {
namespace {

constexpr const char* kReport = R"({
  "levels": [
    {"level": "L0", "vertices": 1350, "triangles": 2696, "coverage_1mm": 0.5,
     "metrics": {"hausdorff_m": 0.02, "forward": {"mean_m": 0.001, "rms_m": 0.002},
                 "backward": {"mean_m": 0.003, "rms_m": 0.004}}},
    {"level": "L3", "vertices": 86000, "metrics": {"forward": {"rms_m": 0.0002}}},
    {"level": "adaptive", "vertices": 5000, "note": "text is not a figure"},
    "not a row"
  ]})";

TEST(LevelReport, RowsFromReportJson) {
  const auto rows = level_rows_from_report_json(kReport);
  ASSERT_EQ(rows.size(), 3u) << "three object rows";
  EXPECT_EQ(rows[0].level, 0);
  EXPECT_EQ(rows[0].name, "L0");
  EXPECT_EQ(rows[0].vertices(), 1350);
  EXPECT_EQ(rows[0].triangles(), 2696);
  EXPECT_DOUBLE_EQ(rows[0].forward_mean_m(), 0.001);
  EXPECT_DOUBLE_EQ(rows[0].forward_rms_m(), 0.002);
  EXPECT_DOUBLE_EQ(rows[0].backward_rms_m(), 0.004);
  EXPECT_DOUBLE_EQ(rows[0].hausdorff_m(), 0.02);
  EXPECT_DOUBLE_EQ(rows[0].coverage_1mm(), 0.5);
  EXPECT_TRUE(std::isnan(rows[0].coverage_5mm())) << "an absent figure is NaN, not 0";
  EXPECT_EQ(rows[1].level, 3);
  EXPECT_DOUBLE_EQ(rows[1].forward_rms_m(), 0.0002);
  EXPECT_EQ(rows[2].level, -1) << "the adaptive row is not a uniform level";
  EXPECT_EQ(rows[2].metrics.count("note"), 0u) << "only numbers are figures";
}

TEST(LevelReport, MalformedReportsGiveNoRows) {
  for (const char* bad : {"", "not json", "[]", R"({"levels": 3})", R"({"levels": {}})"}) {
    EXPECT_TRUE(level_rows_from_report_json(bad).empty()) << bad;
  }
}

TEST(LevelReport, ProtoRoundTrip) {
  for (const LevelReportRow& row : level_rows_from_report_json(kReport)) {
    scanrig::v1::LevelReport wire;
    to_proto(row, &wire);
    EXPECT_EQ(from_proto(wire), row) << row.name;
  }
}

TEST(LevelReport, HostileNamesAreCut) {
  scanrig::v1::LevelReport wire;
  wire.set_name(std::string(10'000, 'x'));
  (*wire.mutable_metrics())[std::string(10'000, 'k')] = 1;
  const LevelReportRow row = from_proto(wire);
  EXPECT_LE(row.name.size(), 64u);
  ASSERT_EQ(row.metrics.size(), 1u);
  EXPECT_LE(row.metrics.begin()->first.size(), 128u);
}

TEST(JobContract, RetryClassification) {
  for (const char* final_code : {"INVALID_ARGUMENT", "FAILED_PRECONDITION", "NOT_FOUND",
                                 "RESOURCE_EXHAUSTED", "CANCELLED"}) {
    EXPECT_FALSE(is_retryable_code(final_code)) << final_code << " means the input is bad";
  }
  for (const char* transient : {"UNAVAILABLE", "INTERNAL", "DEADLINE_EXCEEDED", "ABORTED"}) {
    EXPECT_TRUE(is_retryable_code(transient)) << transient;
  }
}

}  // namespace
}  // namespace scanrig::service
