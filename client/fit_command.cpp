// scanrig fit SOURCE TARGET --out fitted.ply [--mode rpm|icp|cicp]: one fit from files, for
// comparisons with other registration tools (paper section 4; docs/pipeline.md, "fit"). SOURCE is
// the control mesh (its shape is the default local shape), TARGET a scan mesh or point cloud.
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <cstdio>
#include <string>

#include "client/command.h"
#include "core/huge_page_heap.h"
#include "fit/fit.h"
#include "io/mesh_file.h"

namespace scanrig::cli {
namespace {

struct FitOptions {
  std::string source;
  std::string target;
  std::string out;
  std::string mode = "rpm";
  FitSettings settings;
  bool quiet = false;
};

int run_fit(const FitOptions& o) {
  auto fail = [](const Status& s) {
    std::fprintf(stderr, "scanrig fit: %s\n", std::string(s.message()).c_str());
    return kExitFailed;
  };
  FitSettings settings = o.settings;
  const StatusOr<FitMode> mode = parse_fit_mode(o.mode);
  if (!mode.ok()) return fail(mode.status());
  settings.mode = *mode;
  if (const Status s = settings.validate(); !s.ok()) return fail(s);
  // A short process that reads a scan, builds its levels and trees and exits: huge pages spare
  // it most of its page faults.
  const HugePageHeapReport heap = back_heap_with_huge_pages({});
  spdlog::debug("fit: heap {} MiB advised for huge pages{}", heap.advised_bytes >> 20,
                heap.advised ? "" : " (" + heap.message + ")");

  StatusOr<TriangleMesh> source = read_mesh(o.source);
  if (!source.ok()) return fail(source.status());
  StatusOr<Scan> target = read_scan(o.target);
  if (!target.ok()) return fail(target.status());
  // A mesh scan: its vertices with area-weighted normals (the file's own normals if any), made
  // from the mesh directly rather than from a copy of its points.
  const PointCloud cloud = target->is_mesh() && !target->mesh.has_normals()
                               ? scan_from_mesh(target->mesh)
                               : target->points();

  StatusOr<FitResult> result = fit(*source, cloud, settings);
  if (!result.ok()) return fail(result.status());
  const FitReport& r = result->report;
  if (const Status s = write_mesh(o.out, result->mesh); !s.ok()) return fail(s);
  if (!o.quiet) {
    std::printf(
        "%s: %d iterations, %zu temperatures, vertex-to-scan mean %.3f mm (was %.3f), max %.3f "
        "mm, matched %.1f %%, flipped %d, min angle %.2f deg, %.3f s\n",
        r.message.c_str(), r.iterations, r.temperatures.size(), 1000 * r.final_distances.mean_m,
        1000 * r.initial_distances.mean_m, 1000 * r.final_distances.max_m, 100 * r.matched_fraction,
        r.output_quality.flipped_triangles, r.output_quality.min_angle_deg, r.total_seconds);
  }
  return r.termination == FitTermination::kCancelled ? kExitCancelled : kExitOk;
}

}  // namespace

void add_fit_command(CLI::App& app, CommandResult& result) {
  auto opts = std::make_shared<FitOptions>();
  CLI::App* cmd = app.add_subcommand(
      "fit", "Fit a control mesh to a scan (shape-constrained RPM, or ICP / constrained ICP)");
  cmd->add_option("source", opts->source, "control mesh (.ply, .obj, .drc)")->required();
  cmd->add_option("target", opts->target, "scan mesh or point cloud (.ply, .obj, .drc)")
      ->required();
  cmd->add_option("--out,-o", opts->out, "fitted mesh to write (.ply, .obj, .drc)")->required();
  cmd->add_option("--mode", opts->mode, "rpm (default), icp or cicp")->capture_default_str();
  cmd->add_option("--lambda", opts->settings.lambda, "shape-constraint weight")
      ->capture_default_str();
  cmd->add_option("--k", opts->settings.k_nearest, "candidate scan points per vertex")
      ->capture_default_str();
  cmd->add_option("--step", opts->settings.step_size, "explicit Euler step")->capture_default_str();
  cmd->add_option("--annealing-rate", opts->settings.annealing_rate, "T <- rate * T")
      ->capture_default_str();
  cmd->add_option("--final-temperature", opts->settings.final_temperature_m2, "T_final, m^2")
      ->capture_default_str();
  cmd->add_option("--max-iterations", opts->settings.max_iterations, "total iteration limit")
      ->capture_default_str();
  cmd->add_option("--time-limit", opts->settings.time_limit_s, "seconds, 0 = none")
      ->capture_default_str();
  cmd->add_option("--threads", opts->settings.threads, "worker threads")->capture_default_str();
  cmd->add_flag("--quiet,-q", opts->quiet, "print nothing on success");
  cmd->callback([opts, &result] { result.exit_code = run_fit(*opts); });
}

}  // namespace scanrig::cli
