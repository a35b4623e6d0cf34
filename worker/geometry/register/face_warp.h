#pragma once
// The facial RBF warp of paper Eq. 5: scattered-data interpolation of the offsets between the
// posed model's facial points and the scan's, with the thin-plate kernel phi(r) = r^3 in 3D.
#include <array>
#include <vector>

#include "core/status.h"
#include "core/vec.h"

namespace scanrig {

/// f(p) = sum_k c_k |p - p_k|^3 + a_0 p.x + a_1 p.y + a_2 p.z + a_3 (Eq. 5), with the side
/// conditions sum_k c_k = 0 and sum_k c_k p_k^T = 0 that remove the affine part from the radial
/// sum.
struct RbfWarp {
  std::vector<Vec3> centres;
  std::vector<Vec3> weights;   ///< c_k
  std::array<Vec3, 4> affine;  ///< a_0..a_3
  Vec3 operator()(Vec3 p) const;
};

/// Solves the symmetric (N+4) x (N+4) system [[Phi, P], [P^T, 0]] [c; a] = [f; 0] by LU, as the
/// paper does. Needs at least 4 centres not all in one plane (the affine part must be
/// determined), all distinct; otherwise InvalidArgument. The returned warp interpolates
/// `values` at `centres` to rounding (checked; a larger solve residual is an error).
StatusOr<RbfWarp> fit_rbf_warp(const std::vector<Vec3>& centres, const std::vector<Vec3>& values);

}  // namespace scanrig
