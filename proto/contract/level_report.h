#pragma once
// The job's per-level error table as a type: one row per reconstructed level (L0-L4, the
// adaptive mesh). The pipeline writes it into report.json ("levels") and returns it as rows
// (level_rows_from_json, the one reader of that table); the job runner sends the rows to the
// worker; the front end stores them and returns them in Job.levels (level_report_proto.h maps
// them); the CLI prints them through the named accessors. The figure keys are defined here and
// nowhere else.
//
//   std::vector<LevelReportRow> rows = level_rows_from_report_json(report_text);
//   std::printf("%s %.3f mm\n", rows[3].name.c_str(), 1e3 * rows[3].forward_rms_m());
#include <cmath>
#include <map>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <string_view>
#include <vector>

namespace scanrig::service {

/// Keys of the figures every row carries (report.json's row, nested objects joined with '.').
/// Distances in metres, coverage as a fraction of the scan's area.
namespace level_keys {
inline constexpr std::string_view kVertices = "vertices";
inline constexpr std::string_view kTriangles = "triangles";
inline constexpr std::string_view kForwardMean = "forward.mean_m";  ///< reconstruction -> scan
inline constexpr std::string_view kForwardRms = "forward.rms_m";
inline constexpr std::string_view kBackwardMean = "backward.mean_m";  ///< scan -> reconstruction
inline constexpr std::string_view kBackwardRms = "backward.rms_m";
inline constexpr std::string_view kHausdorff = "hausdorff_m";
inline constexpr std::string_view kCoverage1mm = "coverage_1mm";
inline constexpr std::string_view kCoverage5mm = "coverage_5mm";
/// Reconstruction -> scan where the scan has surface, and the share of the reconstruction's
/// area over the scan's holes (its closest scan point on the scan's boundary).
inline constexpr std::string_view kForwardObservedRms = "forward_observed.rms_m";
inline constexpr std::string_view kForwardOverHoles = "forward.over_holes_fraction";
}  // namespace level_keys

struct LevelReportRow {
  /// 0 is the control mesh, each level above one subdivision step; -1 for a row that is not a
  /// uniform level (the adaptive mesh).
  int level = -1;
  std::string name;  ///< "L0" .. "L4", "adaptive"
  /// Every numeric figure of the row, by key (level_keys and any the pipeline adds).
  std::map<std::string, double> metrics;

  /// The figure under `key`, NaN when the row has none (a row from an older worker).
  double figure(std::string_view key) const;
  double vertices() const { return figure(level_keys::kVertices); }
  double triangles() const { return figure(level_keys::kTriangles); }
  double forward_mean_m() const { return figure(level_keys::kForwardMean); }
  double forward_rms_m() const { return figure(level_keys::kForwardRms); }
  double backward_mean_m() const { return figure(level_keys::kBackwardMean); }
  double backward_rms_m() const { return figure(level_keys::kBackwardRms); }
  double hausdorff_m() const { return figure(level_keys::kHausdorff); }
  double coverage_1mm() const { return figure(level_keys::kCoverage1mm); }
  double coverage_5mm() const { return figure(level_keys::kCoverage5mm); }
  double forward_observed_rms_m() const { return figure(level_keys::kForwardObservedRms); }
  double forward_over_holes() const { return figure(level_keys::kForwardOverHoles); }

  friend bool operator==(const LevelReportRow&, const LevelReportRow&) = default;
};

/// report.json's "levels" table as rows: {"levels": [{"level": "L0", "vertices": ...,
/// "metrics": {"hausdorff_m": ..., "forward": {"rms_m": ...}}}, ...]}. Numeric leaves become
/// figures (the "metrics" object's keys without a prefix); a document without the table, or
/// one that is not JSON, gives no rows.
std::vector<LevelReportRow> level_rows_from_report_json(std::string_view report_json);

/// The same for the table itself (report.json's "levels" array, as the pipeline builds it):
/// how the pipeline hands its rows to the job runner without a round trip through text.
std::vector<LevelReportRow> level_rows_from_json(const nlohmann::json& levels);

}  // namespace scanrig::service
