#pragma once
// The fit's loops (fit/fit.h has the algorithm): the explicit step that moves the model
// (fit_step.cpp), the annealing schedule that drives robust point matching (anneal.cpp, with
// fit/matcher.h) and the surface refinement after it (surface_refine.cpp); fit.cpp checks the
// inputs, builds the scan levels (fit/scan_levels.h) and chains them. Internal to the fit module.
//
//   EulerStepper stepper(model, shape, settings);
//   FitRun run{model, shape, settings, control, watch, levels, ...};
//   const bool stopped = anneal(run);
//   if (!stopped) refine_surface(run, *refine_level_for(levels, stepper.mean_edge_m()).level);
#include <memory>
#include <vector>

#include "core/progress.h"
#include "core/stopwatch.h"
#include "core/vec.h"
#include "fit/fit.h"
#include "fit/fold_guard.h"
#include "fit/scan_levels.h"
#include "fit/shape_model.h"
#include "mesh/triangle_mesh.h"

namespace scanrig::fit_detail {

/// Unit vertex normals of the mesh (faces, x): the sums of their faces' area-weighted normals.
void vertex_normals(const std::vector<Face>& faces, const std::vector<Vec3>& x,
                    std::vector<Vec3>& n);

/// One explicit Euler step (Eq. 18 plus the shape force) of every vertex, clamped, then the
/// fold guard (when FitSettings::fold_guard asks for it outside ICP mode).
class EulerStepper {
 public:
  /// `model`: the control mesh; its positions are the fold guard's reference and set the clamp.
  EulerStepper(const TriangleMesh& model, const ShapeModel& shape, const FitSettings& settings);

  /// x_i += dt (force_i + lambda (xbar_i - x_i)), each step at most max_step_m() long, then the
  /// fold guard's repair (its held vertices counted in report.guarded_vertex_steps); returns the
  /// largest step taken, m.
  double step(std::vector<Vec3>& x, const std::vector<Vec3>& force, double lambda,
              FitReport& report);

  /// The control mesh's mean edge length, m.
  double mean_edge_m() const { return mean_edge_m_; }
  /// A quarter of the mean edge: one vertex cannot jump across its neighbours in one step.
  double max_step_m() const { return max_step_m_; }

 private:
  const ShapeModel& shape_;
  double dt_;
  double mean_edge_m_ = 0;
  double max_step_m_ = 0;
  std::unique_ptr<FoldGuard> guard_;
  std::vector<Vec3> target_, x_old_;
};

/// What the annealing and the refinement of one fit share.
struct FitRun {
  const TriangleMesh& model;
  const ShapeModel& shape;
  const FitSettings& settings;
  const StageControl& control;
  const Stopwatch& watch;  ///< since fit() started: the time limit counts from there
  const std::vector<IndexedLevel>& levels;
  bool use_normals;   ///< the scan has normals, given or estimated
  double t_init_m2;   ///< the first temperature (RPM)
  double t_final_m2;  ///< the last temperature
  double lambda0;     ///< the shape weight at T_init (0 in ICP mode)
  EulerStepper& stepper;
  std::vector<Vec3>& x;  ///< the model's positions, moved by the fit
  FitReport& report;
};

/// Whether the fit must stop now: its control was cancelled, or it has run longer than
/// FitSettings::time_limit_s; report.termination then says which.
bool cancelled_or_out_of_time(FitRun& run);

/// The temperature loop (Eq. 14-18): in mode kRpm from T_init down to T_final, matching at the
/// scan level each temperature asks for; the ICP modes run one pass at T_final. Returns true
/// when the fit was stopped (cancelled, time or iteration limit: report.termination says which).
bool anneal(FitRun& run);

/// The scan level the surface refinement matches: about 7-28 points per face of a control mesh
/// of mean edge `mean_edge_m`, the finest existing level with spacing <= mean edge / 4, or a
/// voxel average of the full scan at that spacing (then held in `own`). Reads `levels` only, so
/// it may run beside the annealing.
struct RefineLevel {
  std::unique_ptr<ScanLevel> own;
  const ScanLevel* level = nullptr;
};
RefineLevel refine_level_for(const std::vector<IndexedLevel>& levels, double mean_edge_m);

/// Point-to-surface refinement after annealing (FitSettings::surface_refine_iterations),
/// against `level` (refine_level_for's).
void refine_surface(FitRun& run, const ScanLevel& level);

}  // namespace scanrig::fit_detail
