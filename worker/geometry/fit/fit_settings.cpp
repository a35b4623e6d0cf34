// FitSettings::validate and the fit modes' names, apart from the algorithm so that a front end can
// check a job's settings without linking the stage (the scanrig_settings library).
#include "fit/fit.h"

#include <cmath>
#include <string>

namespace scanrig {

const char* fit_mode_name(FitMode mode) {
  switch (mode) {
    case FitMode::kRpm:
      return "rpm";
    case FitMode::kIcp:
      return "icp";
    case FitMode::kConstrainedIcp:
      return "cicp";
  }
  return "?";
}

StatusOr<FitMode> parse_fit_mode(const std::string& name) {
  if (name == "rpm") return FitMode::kRpm;
  if (name == "icp") return FitMode::kIcp;
  if (name == "cicp") return FitMode::kConstrainedIcp;
  return absl::InvalidArgumentError("unknown fit mode '" + name + "' (expected rpm, icp or cicp)");
}

Status FitSettings::validate() const {
  auto bad = [](const std::string& m) { return absl::InvalidArgumentError("fit settings: " + m); };
  if (!(lambda >= 0) || !std::isfinite(lambda)) return bad("lambda must be finite and >= 0");
  if (k_nearest < 1 || k_nearest > 64) return bad("k_nearest must be in [1, 64]");
  if (!(step_size > 0 && step_size <= 1)) return bad("step_size must be in (0, 1]");
  if (!(annealing_rate > 0 && annealing_rate < 1)) return bad("annealing_rate must be in (0, 1)");
  if (!(initial_temperature_m2 >= 0) || !std::isfinite(initial_temperature_m2))
    return bad("initial_temperature_m2 must be >= 0 (0 = automatic)");
  if (!(max_initial_temperature_m2 > 0) || !std::isfinite(max_initial_temperature_m2))
    return bad("max_initial_temperature_m2 must be > 0");
  if (!(final_temperature_m2 > 0) || !std::isfinite(final_temperature_m2))
    return bad("final_temperature_m2 must be > 0");
  if (!(convergence_fraction > 0 && convergence_fraction <= 1))
    return bad("convergence_fraction must be in (0, 1]");
  if (!(slack_distance_factor > 0) || !std::isfinite(slack_distance_factor))
    return bad("slack_distance_factor must be > 0");
  if (sinkhorn_iterations < 0 || sinkhorn_iterations > 100)
    return bad("sinkhorn_iterations must be in [0, 100]");
  if (!(min_normal_dot >= -1 && min_normal_dot < 1))
    return bad("min_normal_dot must be in [-1, 1)");
  if (!(final_lambda_fraction > 0 && final_lambda_fraction <= 1))
    return bad("final_lambda_fraction must be in (0, 1]");
  if (!(tangential_weight >= 0 && tangential_weight <= 1))
    return bad("tangential_weight must be in [0, 1]");
  if (!(min_angle_fraction >= 0 && min_angle_fraction < 1))
    return bad("min_angle_fraction must be in [0, 1)");
  if (!(reference_min_angle_deg >= 0 && reference_min_angle_deg < 60))
    return bad("reference_min_angle_deg must be in [0, 60) (0 = the input's)");
  if (surface_refine_iterations < 0 || surface_refine_iterations > 1000)
    return bad("surface_refine_iterations must be in [0, 1000]");
  if (max_iterations_per_temperature < 1) return bad("max_iterations_per_temperature must be >= 1");
  if (max_iterations < 1) return bad("max_iterations must be >= 1");
  if (!(time_limit_s >= 0)) return bad("time_limit_s must be >= 0 (0 = none)");
  if (threads < 1 || threads > 64) return bad("threads must be in [1, 64]");
  if (!(poor_fit_distance_m > 0)) return bad("poor_fit_distance_m must be > 0");
  return absl::OkStatus();
}

}  // namespace scanrig
