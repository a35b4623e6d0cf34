#include "fit/fit.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <future>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "core/stopwatch.h"
#include "fit/fit_detail.h"
#include "fit/scan_levels.h"
#include "fit/shape_model.h"

namespace scanrig {
namespace {

using fit_detail::IndexedLevel;

// InvalidArgument naming what is wrong with the model or the scan.
Status check_inputs(const TriangleMesh& model, const PointCloud& scan) {
  if (model.positions.empty() || model.faces.empty()) {
    return absl::InvalidArgumentError("fit: the model mesh is empty");
  }
  if (scan.positions.empty()) return absl::InvalidArgumentError("fit: the scan has no points");
  if (scan.has_normals() && scan.normals.size() != scan.positions.size()) {
    return absl::InvalidArgumentError("fit: the scan has " + std::to_string(scan.normals.size()) +
                                      " normals for " + std::to_string(scan.positions.size()) +
                                      " points");
  }
  if (scan.positions.size() > std::numeric_limits<uint32_t>::max() / 2) {
    return absl::InvalidArgumentError("fit: the scan has too many points");
  }
  for (size_t j = 0; j < scan.positions.size(); ++j) {
    if (!is_finite(scan.positions[j])) {
      return absl::InvalidArgumentError("fit: scan point " + std::to_string(j) + " is not finite");
    }
  }
  for (size_t i = 0; i < model.positions.size(); ++i) {
    if (!is_finite(model.positions[i])) {
      return absl::InvalidArgumentError("fit: model vertex " + std::to_string(i) +
                                        " is not finite");
    }
  }
  return absl::OkStatus();
}

// T_init: the setting, or else the squared largest vertex-to-scan distance (capped), never
// below T_final.
double initial_temperature(const FitSettings& settings, const FitDistances& initial) {
  double t_init = settings.initial_temperature_m2;
  if (t_init == 0) {
    t_init = std::min(initial.max_m * initial.max_m, settings.max_initial_temperature_m2);
  }
  return std::max(t_init, settings.final_temperature_m2);
}

// The verdict on the fitted mesh (a poor fit is a report, not an error) and the report's message.
void judge(const FitSettings& settings, FitReport& report) {
  if (report.final_distances.mean_m > settings.poor_fit_distance_m) {
    report.poor_fit = true;
    report.poor_fit_reason = "mean vertex-to-scan distance " +
                             std::to_string(report.final_distances.mean_m * 1000) + " mm exceeds " +
                             std::to_string(settings.poor_fit_distance_m * 1000) + " mm";
  } else if (report.matched_fraction < 0.5) {
    report.poor_fit = true;
    report.poor_fit_reason = "only " + std::to_string(report.matched_fraction * 100) +
                             " % of the vertices matched the scan";
  }
  report.message = std::string(fit_mode_name(settings.mode)) + " fit " +
                   fit_termination_name(report.termination) + " after " +
                   std::to_string(report.iterations) + " iterations" +
                   (report.poor_fit ? "; poor fit: " + report.poor_fit_reason : "");
}

}  // namespace

const char* fit_termination_name(FitTermination t) {
  switch (t) {
    case FitTermination::kConverged:
      return "converged";
    case FitTermination::kIterationLimit:
      return "iteration_limit";
    case FitTermination::kTimeLimit:
      return "time_limit";
    case FitTermination::kCancelled:
      return "cancelled";
  }
  return "?";
}

PointCloud scan_from_mesh(const TriangleMesh& scan_mesh) {
  PointCloud cloud;
  cloud.positions = scan_mesh.positions;
  cloud.normals.resize(cloud.positions.size());
  fit_detail::vertex_normals(scan_mesh.faces, scan_mesh.positions, cloud.normals);
  cloud.colors = scan_mesh.colors;
  return cloud;
}

StatusOr<FitResult> fit(const TriangleMesh& model, const PointCloud& scan,
                        const FitSettings& settings, const StageControl& control) {
  const Stopwatch watch;
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  SCANRIG_RETURN_IF_ERROR(check_inputs(model, scan));
  const bool constrained = settings.mode != FitMode::kIcp;
  SCANRIG_ASSIGN_OR_RETURN(ShapeModel shape, ShapeModel::build(model));

  FitResult result;
  FitReport& report = result.report;
  report.mode = settings.mode;
  report.scan_points = static_cast<int>(scan.positions.size());
  report.faces_with_substitute_frame = shape.stats().faces_with_substitute_frame;
  report.faces_without_frame = shape.stats().faces_without_frame;

  std::vector<IndexedLevel> levels;
  levels.push_back(fit_detail::full_level(scan));
  const bool use_normals = scan.has_normals() || scan.positions.size() >= 3;
  const double spacing0 = levels[0].level->spacing_m;
  report.scan_spacing_m = spacing0;

  std::vector<Vec3> x = model.positions;
  report.initial_distances = fit_detail::vertex_distances(levels[0], x);

  const bool rpm = settings.mode == FitMode::kRpm;
  const double t_init = initial_temperature(settings, report.initial_distances);
  const double t_final = settings.final_temperature_m2;
  report.initial_temperature_m2 = rpm ? t_init : t_final;
  if (rpm && settings.coarse_to_fine && spacing0 > 0) {
    fit_detail::add_coarse_levels(levels, t_init, x.size(), settings.threads);
  }
  report.scan_levels = static_cast<int>(levels.size());
  report.setup_seconds = watch.seconds();

  fit_detail::EulerStepper stepper(model, shape, settings);
  fit_detail::FitRun run{
      model,   shape,       settings, control, watch,
      levels,  use_normals, t_init,   t_final, constrained ? settings.lambda : 0.0,
      stepper, x,           report};
  // Surface refinement (RPM only: the ICP baselines of Fig. 7 stay as the paper has them). Its
  // scan level is voxel-averaged from level 0 while the annealing runs, which leaves the second
  // core mostly idle; both only read the levels.
  const bool refining = rpm && settings.surface_refine_iterations > 0;
  std::future<fit_detail::RefineLevel> refine_level;
  if (refining) {
    refine_level =
        std::async(settings.threads > 1 ? std::launch::async : std::launch::deferred,
                   [&] { return fit_detail::refine_level_for(levels, stepper.mean_edge_m()); });
  }
  const bool stopped = fit_detail::anneal(run);
  if (refining && !stopped) {
    const fit_detail::RefineLevel refine = refine_level.get();
    fit_detail::refine_surface(run, *refine.level);
  }

  report.matched_fraction =
      report.temperatures.empty() ? 0 : report.temperatures.back().matched_fraction;
  report.final_distances = fit_detail::vertex_distances(levels[0], x);
  result.mesh = model;
  result.mesh.positions = x;
  result.mesh.normals.resize(x.size());
  fit_detail::vertex_normals(model.faces, x, result.mesh.normals);
  report.input_quality = measure_mesh_quality(model, model);
  report.output_quality = measure_mesh_quality(result.mesh, model);
  judge(settings, report);
  report.total_seconds = watch.seconds();
  spdlog::debug("{} ({:.3f} s)", report.message, report.total_seconds);
  return result;
}

}  // namespace scanrig
