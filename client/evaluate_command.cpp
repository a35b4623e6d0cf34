// scanrig evaluate A B [--samples N] [--heatmap out.ply]: Metro-style surface distances between
// two mesh files (paper section 6.1, Eq. 22-23; docs/pipeline.md, "evaluate"): mean, RMS and
// maximum from A to B and from B to A, and the Hausdorff distance. --heatmap writes A with
// per-vertex colours (blue = 0 to red = the largest error) and an "error_m" scalar.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>

#include "client/command.h"
#include "io/mesh_file.h"
#include "metrics/surface_distance.h"

namespace scanrig::cli {
namespace {

struct EvaluateOptions {
  std::string a, b;
  std::string heatmap;
  double heatmap_max_mm = 0;
  MetricSettings settings;
};

int run_evaluate(const EvaluateOptions& o) {
  auto fail = [](const Status& s) {
    std::fprintf(stderr, "scanrig evaluate: %s\n", std::string(s.message()).c_str());
    return kExitFailed;
  };
  MetricSettings settings = o.settings;
  settings.per_vertex_error = !o.heatmap.empty();
  if (const Status s = settings.validate(); !s.ok()) return fail(s);
  StatusOr<TriangleMesh> a = read_mesh(o.a);
  if (!a.ok()) return fail(a.status());
  StatusOr<TriangleMesh> b = read_mesh(o.b);
  if (!b.ok()) return fail(b.status());
  StatusOr<MetricReport> r = evaluate(*a, *b, settings);
  if (!r.ok()) return fail(r.status());

  std::printf("A: %s (%d vertices, %d triangles, %.4f m^2)\n", o.a.c_str(), a->vertex_count(),
              a->face_count(), r->forward.area_m2);
  std::printf("B: %s (%d vertices, %d triangles, %.4f m^2)\n", o.b.c_str(), b->vertex_count(),
              b->face_count(), r->backward.area_m2);
  std::printf("%lld area-uniform samples per direction, %d threads, %.2f M samples/s\n\n",
              static_cast<long long>(r->samples_per_direction), r->threads,
              r->samples_per_second / 1e6);
  std::printf("| direction | samples | mean (mm) | RMS (mm) | max (mm) |\n|---|---|---|---|---|\n");
  auto row = [](const char* name, const DirectionalDistance& d) {
    std::printf("| %s | %lld | %.4f +- %.4f | %.4f +- %.4f | %.4f |\n", name,
                static_cast<long long>(d.samples), d.mean_m * 1e3, d.mean_bound_m * 1e3,
                d.rms_m * 1e3, d.rms_bound_m * 1e3, d.max_m * 1e3);
  };
  row("A -> B", r->forward);
  row("B -> A", r->backward);
  std::printf("\nHausdorff distance: %.4f mm\n", r->hausdorff_m * 1e3);

  if (!o.heatmap.empty()) {
    TriangleMesh heat = std::move(*a);
    if (const Status s = color_by_error(heat, r->vertex_error_m, o.heatmap_max_mm * 1e-3);
        !s.ok()) {
      return fail(s);
    }
    if (const Status s = write_mesh(o.heatmap, heat); !s.ok()) return fail(s);
    std::printf("heat map (A coloured by its distance to B): %s\n", o.heatmap.c_str());
  }
  return kExitOk;
}

}  // namespace

void add_evaluate_command(CLI::App& app, CommandResult& result) {
  auto opts = std::make_shared<EvaluateOptions>();
  CLI::App* cmd = app.add_subcommand(
      "evaluate", "Surface distances between two meshes (Metro-style mean / RMS / Hausdorff)");
  cmd->add_option("a", opts->a, "first mesh, S1 (.ply, .obj, .drc)")->required();
  cmd->add_option("b", opts->b, "second mesh, S2 (.ply, .obj, .drc)")->required();
  cmd->add_option("--samples", opts->settings.samples,
                  "samples per direction; 0 = automatic (rounds of samples until mean and RMS "
                  "are within --target of their value at 3 standard errors)")
      ->capture_default_str();
  cmd->add_option("--target", opts->settings.target_relative_error,
                  "relative bound on mean and RMS for the automatic count")
      ->capture_default_str();
  cmd->add_flag("--precise", opts->settings.precise,
                "fixed dense count instead: max(1M, 10 per face of the larger mesh)");
  cmd->add_option("--heatmap", opts->heatmap,
                  "write A with per-vertex error colours (.ply keeps the colours)");
  cmd->add_option("--heatmap-max-mm", opts->heatmap_max_mm,
                  "error shown in red; 0 = the largest vertex error")
      ->capture_default_str();
  cmd->add_option("--threads", opts->settings.threads, "0 = all hardware threads")
      ->capture_default_str();
  cmd->add_option("--seed", opts->settings.seed, "sample positions")->capture_default_str();
  cmd->callback([opts, &result] { result.exit_code = run_evaluate(*opts); });
}

}  // namespace scanrig::cli
