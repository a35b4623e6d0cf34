#include "fit/fit_detail.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace scanrig::fit_detail {

void vertex_normals(const std::vector<Face>& faces, const std::vector<Vec3>& x,
                    std::vector<Vec3>& n) {
  std::fill(n.begin(), n.end(), Vec3{});
  for (const Face& f : faces) {
    const Vec3 a = x[static_cast<size_t>(f[0])], b = x[static_cast<size_t>(f[1])],
               c = x[static_cast<size_t>(f[2])];
    const Vec3 fn = cross(b - a, c - a);
    for (int32_t v : f) n[static_cast<size_t>(v)] += fn;
  }
  for (Vec3& v : n) v = normalized(v);
}

EulerStepper::EulerStepper(const TriangleMesh& model, const ShapeModel& shape,
                           const FitSettings& settings)
    : shape_(shape), dt_(settings.step_size), target_(model.positions.size()) {
  if (settings.fold_guard && settings.mode != FitMode::kIcp)
    guard_ = std::make_unique<FoldGuard>(model.faces, model.positions, settings.min_angle_fraction,
                                         settings.reference_min_angle_deg * std::numbers::pi / 180);
  // Steps are clamped to a quarter of the mean edge length: one vertex can then not jump across
  // its neighbours in one step (a fold), whatever a far candidate or a skewed frame asks for.
  const std::vector<Vec3>& x = model.positions;
  double mean_edge = 0;
  for (const Face& f : model.faces)
    for (int k = 0; k < 3; ++k)
      mean_edge += distance(x[static_cast<size_t>(f[k])], x[static_cast<size_t>(f[(k + 1) % 3])]);
  mean_edge /= 3.0 * static_cast<double>(model.faces.size());
  mean_edge_m_ = mean_edge;
  max_step_m_ = 0.25 * mean_edge;
}

double EulerStepper::step(std::vector<Vec3>& x, const std::vector<Vec3>& force, double lambda,
                          FitReport& report) {
  if (lambda > 0) shape_.mean_prediction(x, target_);
  x_old_ = x;
  for (size_t i = 0; i < x.size(); ++i) {
    Vec3 f = force[i];
    if (lambda > 0) f += lambda * (target_[i] - x[i]);
    Vec3 delta = dt_ * f;
    const double len2 = squared_norm(delta);
    if (len2 > max_step_m_ * max_step_m_) delta *= max_step_m_ / std::sqrt(len2);
    x[i] += delta;
  }
  if (guard_) report.guarded_vertex_steps += guard_->repair(x_old_, x);
  double largest = 0;
  for (size_t i = 0; i < x.size(); ++i) largest = std::max(largest, squared_norm(x[i] - x_old_[i]));
  return std::sqrt(largest);
}

bool cancelled_or_out_of_time(FitRun& run) {
  if (run.control.cancelled()) {
    run.report.termination = FitTermination::kCancelled;
    return true;
  }
  if (run.settings.time_limit_s > 0 && run.watch.seconds() > run.settings.time_limit_s) {
    run.report.termination = FitTermination::kTimeLimit;
    return true;
  }
  return false;
}

}  // namespace scanrig::fit_detail
