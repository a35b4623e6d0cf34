#pragma once
// The stages chained (docs/pipeline.md): decode -> register -> fit -> map -> reconstruct ->
// evaluate -> export. This is what `scanrig run` executes in the CLI's process and what the
// worker's job runner (worker/runner/, docs/job_protocol.md) executes for a job. Every stage's
// report goes into report.json unchanged, and the file is rewritten after each stage so that a
// failure late in the pipeline keeps what was done.
//
//   PipelineRequest request{.scan_path = "scan.drc", .landmarks_path = "scan.landmarks.json",
//                           .template_name = "mannequin", .out_dir = "out"};
//   StatusOr<PipelineOutcome> outcome = run_pipeline(request, control);
#include <string>
#include <vector>

#include "core/progress.h"
#include "core/status.h"
#include "proto/contract/level_report.h"

namespace scanrig {

struct PipelineRequest {
  std::string scan_path;                    ///< .drc, .ply or .obj; a mesh or a point cloud
  std::string landmarks_path;               ///< landmark JSON (model/landmarks.h)
  std::string template_name = "mannequin";  ///< see load_template()
  std::string makehuman_dir;  ///< for template "makehuman"; default $SCANRIG_MAKEHUMAN_DIR
  std::string out_dir;        ///< created if missing; artifacts and report.json go here
  /// Settings overrides as JSON: {"fit": {"lambda": 0.5}, "map": {"resolution": 1024}, ...}.
  /// Unknown keys are an error, so a typo does not silently run with defaults.
  std::string settings_json;
  /// Stop after this stage ("decode", "register", "fit", "map", "reconstruct", "evaluate",
  /// "export"); empty runs everything.
  std::string last_stage;
};

struct PipelineOutcome {
  std::vector<std::string> artifacts;  ///< file names inside out_dir, report.json first
  std::string summary;                 ///< the human-readable table printed by `scanrig run`
  /// report.json's "levels" table as the job's contract types it (one row per reconstructed
  /// level; empty when the run stopped before reconstruct): what the job runner returns.
  std::vector<service::LevelReportRow> levels;
};

/// Runs the pipeline. An input the stages reject gives InvalidArgument (or NotFound /
/// FailedPrecondition) naming the problem; report.json then holds the stages that completed.
StatusOr<PipelineOutcome> run_pipeline(const PipelineRequest& request, const StageControl& control);

/// The names of the stages in order.
const std::vector<std::string>& pipeline_stages();

}  // namespace scanrig
