// The pelt layout's ARAP local/global iterations (Liu et al. 2008; mesh/pelt_uv.h).
#include "mesh/pelt_uv_detail.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <numeric>
#include <queue>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <utility>

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseLU>

#include "absl/strings/str_cat.h"

namespace scanrig::pelt_detail {

// ARAP local/global iterations from an injective start; a step that breaks injectivity is
// rejected and ends the iterations.
StatusOr<ArapResult> arap(const std::vector<Triangle2>& tris, const CutMesh& cut,
                          std::vector<Vec2> uv, const PeltSettings& settings, bool guard) {
  const int n = static_cast<int>(uv.size());
  const std::vector<Edge> boundary = uv_boundary_edges(cut.uv_faces);
  Triplets t;
  add_laplacian(tris, cut.uv_faces, 0, &t);
  SpMat k(n, n);
  k.setFromTriplets(t.begin(), t.end());
  // Pin UV vertex 0 (removes the translation null space).
  const int pinned = 0;
  std::vector<int> index(n, -1);
  int free = 0;
  for (int i = 0; i < n; ++i)
    if (i != pinned) index[i] = free++;
  Triplets rt;
  std::vector<std::pair<int, double>> pinned_column;  // K[r][pinned]
  for (int c = 0; c < k.outerSize(); ++c) {
    for (SpMat::InnerIterator it(k, c); it; ++it) {
      const int r = static_cast<int>(it.row()), col = static_cast<int>(it.col());
      if (index[r] < 0) continue;
      if (index[col] >= 0)
        rt.emplace_back(index[r], index[col], it.value());
      else
        pinned_column.push_back({index[r], it.value()});
    }
  }
  SpMat reduced(free, free);
  reduced.setFromTriplets(rt.begin(), rt.end());
  Eigen::SimplicialLDLT<SpMat> solver(reduced);
  if (solver.info() != Eigen::Success) return absl::InternalError("ARAP: factorisation failed");

  auto rotations_and_energy = [&](const std::vector<Vec2>& q,
                                  std::vector<std::array<double, 4>>* rot) {
    double energy = 0;
    rot->resize(cut.uv_faces.size());
    for (size_t f = 0; f < cut.uv_faces.size(); ++f) {
      const Triangle2& tri = tris[f];
      if (tri.area <= 0) {
        (*rot)[f] = {1, 0, 0, 1};
        continue;
      }
      const Face& face = cut.uv_faces[f];
      const auto j = jacobian(tri, {q[face[0]], q[face[1]], q[face[2]]});
      const double angle = std::atan2(j[2] - j[1], j[0] + j[3]);
      const double c = std::cos(angle), s = std::sin(angle);
      (*rot)[f] = {c, -s, s, c};
      const double d0 = j[0] - c, d1 = j[1] + s, d2 = j[2] - s, d3 = j[3] - c;
      energy += tri.area * (d0 * d0 + d1 * d1 + d2 * d2 + d3 * d3);
    }
    return energy;
  };

  ArapResult result;
  std::vector<std::array<double, 4>> rot;
  double energy = rotations_and_energy(uv, &rot);
  result.termination = "iteration limit";
  int flips = count_flips(uv, cut.uv_faces);
  std::vector<Vec2> best;
  double best_energy = std::numeric_limits<double>::infinity();
  if (flips == 0 && count_boundary_crossings(uv, boundary) == 0) best = uv, best_energy = energy;
  for (int iter = 0; iter < settings.arap_iterations; ++iter) {
    Eigen::VectorXd bu = Eigen::VectorXd::Zero(free), bv = Eigen::VectorXd::Zero(free);
    for (size_t f = 0; f < cut.uv_faces.size(); ++f) {
      const Triangle2& tri = tris[f];
      if (tri.area <= 0) continue;
      const auto& r = rot[f];
      for (int c = 0; c < 3; ++c) {
        const int i = index[cut.uv_faces[f][c]];
        if (i < 0) continue;
        bu[i] += tri.area * (tri.g[c].x * r[0] + tri.g[c].y * r[1]);
        bv[i] += tri.area * (tri.g[c].x * r[2] + tri.g[c].y * r[3]);
      }
    }
    for (const auto& [r, value] : pinned_column) {
      bu[r] -= value * uv[pinned].x;
      bv[r] -= value * uv[pinned].y;
    }
    const Eigen::VectorXd u = solver.solve(bu), v = solver.solve(bv);
    if (!u.allFinite() || !v.allFinite()) return absl::InternalError("ARAP: solve failed");
    std::vector<Vec2> target = uv;
    for (int i = 0; i < n; ++i)
      if (index[i] >= 0) target[i] = {u[index[i]], v[index[i]]};
    // Backtracking: the global step minimises the energy for the current rotations, which is
    // convex in the UVs, so any step towards it along the segment lowers that energy. Take the
    // longest step that flips no further triangle (a flip-free start stays flip-free).
    double alpha = 1.0;
    std::vector<Vec2> next = target;
    int next_flips = count_flips(next, cut.uv_faces);
    while (guard && next_flips > flips) {
      alpha *= 0.5;
      if (alpha < settings.min_step) break;
      for (int i = 0; i < n; ++i) next[i] = uv[i] + alpha * (target[i] - uv[i]);
      next_flips = count_flips(next, cut.uv_faces);
    }
    if (alpha < settings.min_step) {
      result.termination = "injectivity guard";
      break;
    }
    if (alpha < 1.0) ++result.guarded_steps;
    std::vector<std::array<double, 4>> next_rot;
    const double next_energy = rotations_and_energy(next, &next_rot);
    uv = std::move(next);
    rot = std::move(next_rot);
    flips = next_flips;
    result.iterations = iter + 1;
    // Global overlap (the boundary crossing itself) is not prevented by the step; keep the
    // best iterate that is injective.
    if (flips == 0 && next_energy < best_energy && count_boundary_crossings(uv, boundary) == 0) {
      best_energy = next_energy;
      best = uv;
      result.best_iteration = iter + 1;
    }
    const double decrease = energy - next_energy;
    energy = next_energy;
    if (decrease <= settings.arap_relative_tolerance * std::max(energy, 1e-300)) {
      result.termination = "converged";
      break;
    }
  }
  result.final_crossings = count_boundary_crossings(uv, boundary);
  if (best.empty()) {
    result.valid = false;
    return result;
  }
  result.valid = true;
  result.energy = best_energy;
  result.uv = std::move(best);
  return result;
}

}  // namespace scanrig::pelt_detail
