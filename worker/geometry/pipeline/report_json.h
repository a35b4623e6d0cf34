#pragma once
// Stage reports as JSON for report.json: every field of every report, unchanged, in the units
// of its name. One function per report type; the pipeline assembles them.
#include <nlohmann/json_fwd.hpp>

namespace scanrig {

struct RegisterReport;
struct Pose;
struct Skeleton;
struct FitReport;
struct MapReport;
struct AdaptiveReport;
struct MetricReport;
struct MeshQuality;
struct ExportReport;
struct TemplateCacheReport;
struct FitVerdict;
struct ResidualReport;
struct ScanExtentReport;
struct VectorDisplacementReport;

nlohmann::json to_json(const RegisterReport& report);
/// Joint angles by DOF name, lengths by group name, the root translation.
nlohmann::json to_json(const Pose& pose, const Skeleton& skeleton);
nlohmann::json to_json(const FitReport& report);
nlohmann::json to_json(const MeshQuality& quality);
nlohmann::json to_json(const MapReport& report);
nlohmann::json to_json(const AdaptiveReport& report);
nlohmann::json to_json(const MetricReport& report);
nlohmann::json to_json(const ExportReport& report);
nlohmann::json to_json(const TemplateCacheReport& report);
nlohmann::json to_json(const FitVerdict& verdict);
nlohmann::json to_json(const ResidualReport& report);
nlohmann::json to_json(const ScanExtentReport& report);
nlohmann::json to_json(const VectorDisplacementReport& report);

}  // namespace scanrig
