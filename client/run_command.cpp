// scanrig run: the local, in-process pipeline: run_pipeline, the function the worker's job
// runner (worker/runner/) calls for a job.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <string>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "absl/status/status.h"
#include "client/command.h"
#include "core/file_io.h"
#include "pipeline/run.h"

namespace scanrig::cli {
namespace {

struct RunOptions {
  PipelineRequest request;
  std::string settings_path;
  bool precise = false;
};

int run(RunOptions& options) {
  if (!options.settings_path.empty()) {
    const StatusOr<std::string> text = read_file(options.settings_path);
    if (!text.ok()) {
      std::fprintf(stderr, "scanrig run: cannot open settings file %s\n",
                   options.settings_path.c_str());
      return kExitFailed;
    }
    options.request.settings_json = *text;
  }
  if (options.precise) {
    // Today's fixed sampling density for the evaluation, over whatever the settings say.
    nlohmann::json j = options.request.settings_json.empty()
                           ? nlohmann::json::object()
                           : nlohmann::json::parse(options.request.settings_json, nullptr, false);
    if (j.is_object()) {
      j["metrics"]["precise"] = true;
      options.request.settings_json = j.dump();
    }  // else: run_pipeline reports the settings file's parse error
  }
  StageControl control;
  control.on_progress = [](const ProgressEvent& e) {
    spdlog::debug("{} {:.0f}% {}", e.stage, 100 * e.fraction, e.message);
  };
  const StatusOr<PipelineOutcome> outcome = run_pipeline(options.request, control);
  if (!outcome.ok()) {
    std::fprintf(stderr, "scanrig run: %s: %s\n",
                 absl::StatusCodeToString(outcome.status().code()).c_str(),
                 std::string(outcome.status().message()).c_str());
    return kExitFailed;
  }
  std::fputs(outcome->summary.c_str(), stdout);
  return kExitOk;
}

}  // namespace

void add_run_command(CLI::App& app, CommandResult& result) {
  auto options = std::make_shared<RunOptions>();
  CLI::App* cmd = app.add_subcommand(
      "run",
      "Run the pipeline locally on one scan: decode, register, fit, map, reconstruct, "
      "evaluate, export; writes report.json, the meshes and maps, the rigged avatar.glb and "
      "preview PNGs to --out");
  cmd->add_option("scan", options->request.scan_path, "Scan file (.drc, .ply or .obj)")->required();
  cmd->add_option("--landmarks", options->request.landmarks_path, "Landmark JSON file")->required();
  cmd->add_option("--template", options->request.template_name,
                  "Template: mannequin, makehuman, or a path to NAME.glb")
      ->capture_default_str();
  cmd->add_option("--makehuman-dir", options->request.makehuman_dir,
                  "MakeHuman base_model folder for --template makehuman");
  cmd->add_option("--out", options->request.out_dir, "Output folder")->required();
  cmd->add_option("--settings", options->settings_path, "JSON file of settings overrides");
  cmd->add_option(
      "--until", options->request.last_stage,
      "Stop after this stage (decode, register, fit, map, reconstruct, evaluate, export)");
  cmd->add_flag("--precise", options->precise,
                "Evaluate with the fixed dense sampling (about 10 samples per scan triangle) "
                "instead of sampling until mean and RMS are within 0.5 %");
  cmd->callback([options, &result] { result.exit_code = run(*options); });
}

}  // namespace scanrig::cli
