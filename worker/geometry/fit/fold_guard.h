#pragma once
// The fold guard of the fit's explicit steps (docs/pipeline.md, "fit"). Internal to the fit
// module.
//
//   FoldGuard guard(model.faces, x, settings.min_angle_fraction, reference_min_angle);
//   x_old = x;  /* ... step x ... */
//   report.guarded_vertex_steps += guard.repair(x_old, x);
#include <array>
#include <cstdint>
#include <vector>

#include "core/vec.h"
#include "mesh/triangle_mesh.h"

namespace scanrig::fit_detail {

// Keeps every explicit step free of new folds and slivers: after a step, a face is bad when it
// is folded (its normal against the summed normals of its edge neighbours, the MeshQuality
// criterion), has (nearly) zero area, or has an angle below `min_angle` -- and was none of these
// in the input. The vertices of a bad face and of its edge neighbours have their steps halved,
// and after kShrinkPasses halvings reverted; a face whose closure is fully reverted is back in
// the previous (good) state, so the loop ends with no bad face. The data and shape forces
// then move those vertices again at the next iteration, from a fold-free configuration.
class FoldGuard {
 public:
  /// `x0`: the positions no step may make worse; a face already bad in them is exempt. The
  /// angle floor is min_angle_fraction times the smallest angle of x0 (or reference_min_angle,
  /// radians, when positive).
  FoldGuard(const std::vector<Face>& faces, const std::vector<Vec3>& x0, double min_angle_fraction,
            double reference_min_angle);

  // Repairs x (after a step from x_old); returns the number of vertices held back.
  int repair(const std::vector<Vec3>& x_old, std::vector<Vec3>& x);

 private:
  static constexpr int kShrinkPasses = 2;

  Vec3 scaled_normal(const std::vector<Vec3>& x, size_t f) const;
  double smallest_angle(const std::vector<Vec3>& x, size_t f) const;
  // Uses normals_ (current for f and its neighbours).
  bool bad(const std::vector<Vec3>& x, size_t f) const;
  // Whether a corner angle of face f is below acos(cos_floor) (a floor below 90 degrees):
  // cos(angle) > cos_floor, compared squared, without the atan2 of smallest_angle() -- this runs
  // for every face at every iteration.
  bool has_angle_below(const std::vector<Vec3>& x, size_t f, double cos_floor) const;
  void close_over(size_t f);
  bool near_touched(size_t f) const;

  const std::vector<Face>& faces_;
  std::vector<std::array<int32_t, 3>> neighbours_;
  std::vector<Vec3> normals_;
  std::vector<bool> exempt_;
  std::vector<double> cos_floor_;  // cos of each face's angle floor
  std::vector<uint8_t> held_;
  std::vector<int32_t> touched_;
};

}  // namespace scanrig::fit_detail
