// The annealing schedule of the fit (paper section 4, Eq. 14-18; docs/pipeline.md, "fit"): T
// from T_init down to T_final by FitSettings::annealing_rate, at each temperature the matches
// of fit/matcher.h and explicit steps until the model settles, with the shape weight lambda
// and the scan level following T.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "fit/fit_detail.h"
#include "fit/matcher.h"

namespace scanrig::fit_detail {
namespace {

constexpr size_t kCoverageMaxPointsPerVertex = 2;  // k = 8 candidates then span ~2 sqrt(T)

// The matcher and its per-vertex buffers, kept across temperatures.
struct Matching {
  Matcher matcher;
  std::vector<Vec3> vertex_normals;
  std::vector<Vec3> data_force;
};

// The iterations at temperature t against `level`: candidates, matches, data force and one
// step each, until the largest step is small against sqrt(t). Returns true when the fit was
// stopped (report.termination says why); tr counts the iterations and their figures.
bool iterate(FitRun& run, Matching& matching, const IndexedLevel& level, double t, double lambda,
             FitTemperatureReport& tr) {
  const FitSettings& settings = run.settings;
  const std::vector<Face>& faces = run.model.faces;
  std::vector<Vec3>& x = run.x;
  FitReport& report = run.report;
  Matcher& matcher = matching.matcher;
  std::vector<Vec3>& vn = matching.vertex_normals;
  std::vector<Vec3>& data_f = matching.data_force;
  const bool rpm = settings.mode == FitMode::kRpm;
  const bool use_normals = run.use_normals;
  const double region = std::sqrt(t);
  const double slack_d = settings.slack_distance_factor * std::max(region, level.level->spacing_m);
  const int limit = rpm ? settings.max_iterations_per_temperature : settings.max_iterations;
  for (int it = 0; it < limit; ++it) {
    if (cancelled_or_out_of_time(run)) return true;
    if (report.iterations >= settings.max_iterations) {
      report.termination = FitTermination::kIterationLimit;
      return true;
    }
    vertex_normals(faces, x, vn);
    matcher.update_candidates(x, vn, settings.min_normal_dot, use_normals);
    if (rpm && settings.coverage && level.level->size() <= kCoverageMaxPointsPerVertex * x.size()) {
      matcher.add_reverse_candidates(x, vn, settings.min_normal_dot, use_normals);
    }
    if (rpm) {
      matcher.rpm_weights(t, slack_d * slack_d, settings.sinkhorn_iterations);
    } else {
      matcher.nearest_weights();
    }
    // Point-to-plane once the matching region is finer than the scan's sample spacing.
    const double tangential =
        use_normals && region < level.level->spacing_m ? settings.tangential_weight : 1.0;
    tr.data_energy_m2 = matcher.data_force(x, data_f, tangential);
    const double largest = run.stepper.step(x, data_f, lambda, report);
    ++report.iterations;
    ++tr.iterations;
    tr.largest_step_m = largest;
    // A step at the clamp is still travelling, however small against sqrt(T).
    if (largest <= settings.convergence_fraction * region &&
        largest < 0.5 * run.stepper.max_step_m()) {
      tr.converged = true;
      break;
    }
  }
  return false;
}

}  // namespace

bool anneal(FitRun& run) {
  const FitSettings& settings = run.settings;
  const std::vector<IndexedLevel>& levels = run.levels;
  FitReport& report = run.report;
  const bool rpm = settings.mode == FitMode::kRpm;
  const double t_init = run.t_init_m2;
  const double t_final = run.t_final_m2;
  const double log_span = std::log(t_init / t_final);
  Matching matching{Matcher(run.x.size(), rpm ? settings.k_nearest : 1, settings.threads),
                    std::vector<Vec3>(run.x.size()), std::vector<Vec3>(run.x.size())};

  report.termination = FitTermination::kConverged;
  bool stop = false;
  double t = rpm ? t_init : t_final;
  const IndexedLevel* current = nullptr;
  while (!stop) {
    const IndexedLevel* level = rpm ? level_for(levels, t) : &levels[0];
    if (level != current) {
      matching.matcher.set_level(level);
      current = level;
    }
    FitTemperatureReport tr;
    tr.temperature_m2 = t;
    tr.scan_spacing_m = level->level->spacing_m;
    // Lambda schedule: the full weight at T_init (a rigid, smooth model while the matches are
    // fuzzy), decreasing with log T to final_lambda_fraction x at T_final (the data force then
    // pulls the detail in). ICP modes use their one weight.
    const double anneal_pos =
        rpm && log_span > 0 ? std::clamp(std::log(t / t_final) / log_span, 0.0, 1.0) : 1.0;
    const double lambda =
        run.lambda0 * (settings.final_lambda_fraction +
                       (1 - settings.final_lambda_fraction) * (rpm ? anneal_pos : 1.0));
    stop = iterate(run, matching, *level, t, lambda, tr);
    // The weights of the temperature's last iteration are still the matcher's.
    if (rpm && tr.iterations > 0) tr.entropy_term_m2 = matching.matcher.entropy_term(t);
    tr.matched_fraction = matching.matcher.matched_fraction();
    tr.shape_energy_m2 = lambda > 0 ? lambda * run.shape.energy(run.x) : 0;
    report.temperatures.push_back(tr);
    report.final_temperature_m2 = t;
    if (!stop && !tr.converged && !rpm) report.termination = FitTermination::kIterationLimit;
    if (rpm && !stop && !tr.converged && t <= t_final)
      report.termination = FitTermination::kIterationLimit;
    char msg[96];
    std::snprintf(msg, sizeof msg, "T = %.3g m^2, %d iterations, step %.3g m", t, tr.iterations,
                  tr.largest_step_m);
    run.control.report(
        "fit", rpm && log_span > 0 ? std::clamp(std::log(t_init / t) / log_span, 0.0, 1.0) : 1.0,
        msg);
    if (!rpm || t <= t_final * (1 + 1e-12)) break;
    t = std::max(t * settings.annealing_rate, t_final);
  }
  return stop;
}

}  // namespace scanrig::fit_detail
