// The pelt layout's symmetric Dirichlet refinement by projected Newton (Smith & Schaefer 2015;
// mesh/pelt_uv.h).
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
namespace {

// Symmetric Dirichlet energy of one face, A * (|J|^2 + |J^-1|^2) = A |J|^2 (1 + 1/det^2); +inf
// for a flipped or degenerate UV triangle (the barrier that keeps the map locally injective).
double sd_face_energy(const Triangle2& t, const std::array<double, 4>& j) {
  const double det = j[0] * j[3] - j[1] * j[2];
  if (!(det > 0)) return std::numeric_limits<double>::infinity();
  const double f = j[0] * j[0] + j[1] * j[1] + j[2] * j[2] + j[3] * j[3];
  return t.area * f * (1 + 1 / (det * det));
}

}  // namespace

// Symmetric Dirichlet minimisation by projected Newton (per-face Hessians clamped to positive
// semi-definite) from an injective chart. The line search never crosses zero area (the step is
// capped below the first root of every face's det(J(t)), Smith & Schaefer 2015, section 4) and
// is shortened until the boundary does not cross itself, so every iterate stays injective.
StatusOr<RefineResult> symmetric_dirichlet(const std::vector<Triangle2>& tris, const CutMesh& cut,
                                           std::vector<Vec2> uv, const PeltSettings& settings) {
  const int n = static_cast<int>(uv.size());
  const size_t nf = cut.uv_faces.size();
  const std::vector<Edge> boundary = uv_boundary_edges(cut.uv_faces);
  RefineResult result;
  // Scale the start to the surface's area: the energy is not scale invariant.
  double area_3d = 0, area_uv = 0;
  for (size_t f = 0; f < nf; ++f) {
    area_3d += std::max(tris[f].area, 0.0);
    const Face& face = cut.uv_faces[f];
    area_uv += signed_area(uv[face[0]], uv[face[1]], uv[face[2]]);
  }
  if (!(area_uv > 0) || !(area_3d > 0))
    return absl::FailedPreconditionError("symmetric Dirichlet: degenerate chart");
  const double s0 = std::sqrt(area_3d / area_uv);
  for (Vec2& p : uv) p = s0 * p;

  auto face_jacobian = [&](const std::vector<Vec2>& q, size_t f) {
    const Face& face = cut.uv_faces[f];
    return jacobian(tris[f], {q[face[0]], q[face[1]], q[face[2]]});
  };
  auto total_energy = [&](const std::vector<Vec2>& q) {
    double e = 0;
    for (size_t f = 0; f < nf; ++f) {
      if (tris[f].area <= 0) continue;
      e += sd_face_energy(tris[f], face_jacobian(q, f));
      if (!std::isfinite(e)) return e;
    }
    return e;
  };
  // Boundary barrier (Smith & Schaefer 2015, section 5): for a boundary vertex closer than
  // eps to a non-incident boundary edge, w (eps/d - 1)^2, which grows without bound as the
  // boundary is about to cross itself, so the optimiser slides past instead of stalling.
  // Its Hessian is taken as phi''(d) grad(d) grad(d)^T (positive; the distance's own curvature
  // is dropped).
  std::vector<int32_t> loop = cut.boundary_loop;
  double boundary_length = 0;
  for (const Edge& e : boundary) boundary_length += norm(uv[e[1]] - uv[e[0]]);
  const double eps =
      settings.boundary_barrier_fraction * boundary_length / std::max<size_t>(boundary.size(), 1);
  const double weight = area_3d / static_cast<double>(nf);
  auto barrier = [&](const std::vector<Vec2>& q, Eigen::VectorXd* grad, Triplets* trip) {
    if (!(eps > 0)) return 0.0;
    double e = 0;
    for (int32_t v : loop) {
      const Vec2 p = q[v];
      for (const Edge& edge : boundary) {
        const int32_t a = edge[0], b = edge[1];
        if (v == a || v == b) continue;
        const Vec2 qa = q[a], qb = q[b];
        if (p.x < std::min(qa.x, qb.x) - eps || p.x > std::max(qa.x, qb.x) + eps ||
            p.y < std::min(qa.y, qb.y) - eps || p.y > std::max(qa.y, qb.y) + eps)
          continue;
        const Vec2 ab = qb - qa;
        const double len2 = dot(ab, ab);
        const double t = len2 > 0 ? std::clamp(dot(p - qa, ab) / len2, 0.0, 1.0) : 0.0;
        const Vec2 diff = p - (qa + t * ab);
        const double d = norm(diff);
        if (d >= eps) continue;
        if (!(d > 0)) return std::numeric_limits<double>::infinity();
        const double x = eps / d - 1;
        e += weight * x * x;
        if (grad == nullptr) continue;
        const double d1 = -2 * weight * x * eps / (d * d);
        const double d2 = weight * (2 * eps * eps / (d * d * d * d) + 4 * x * eps / (d * d * d));
        const Vec2 nrm = (1.0 / d) * diff;
        const std::array<int32_t, 3> ids{v, a, b};
        const std::array<double, 3> coef{1.0, -(1 - t), -t};
        std::array<double, 6> gd{};
        std::array<int, 6> dof{};
        for (int k = 0; k < 3; ++k) {
          gd[2 * k] = coef[k] * nrm.x, gd[2 * k + 1] = coef[k] * nrm.y;
          dof[2 * k] = 2 * ids[k], dof[2 * k + 1] = 2 * ids[k] + 1;
        }
        for (int r = 0; r < 6; ++r) {
          (*grad)[dof[r]] += d1 * gd[r];
          for (int c = 0; c < 6; ++c) trip->emplace_back(dof[r], dof[c], d2 * gd[r] * gd[c]);
        }
      }
    }
    return e;
  };
  auto full_energy = [&](const std::vector<Vec2>& q) {
    const double e = total_energy(q);
    return std::isfinite(e) ? e + barrier(q, nullptr, nullptr) : e;
  };

  double energy = full_energy(uv);
  if (!std::isfinite(energy))
    return absl::FailedPreconditionError("symmetric Dirichlet: the start has a flipped triangle");

  // Dof 2i = u, 2i+1 = v of UV vertex i. The barrier changes the sparsity, so each iteration
  // is analysed afresh (cheap at template size).
  SpMat hessian(2 * n, 2 * n);
  Eigen::SimplicialLDLT<SpMat> solver;

  result.termination = "iteration limit";
  Triplets trip;
  trip.reserve(nf * 36 + 2 * n);
  for (int iter = 0; iter < settings.refine_iterations; ++iter) {
    trip.clear();
    Eigen::VectorXd grad = Eigen::VectorXd::Zero(2 * n);
    double diag_scale = 0;
    for (size_t f = 0; f < nf; ++f) {
      const Triangle2& t = tris[f];
      if (t.area <= 0) continue;
      const auto j = face_jacobian(uv, f);
      const Eigen::Vector4d jv(j[0], j[1], j[2], j[3]);
      const double det = j[0] * j[3] - j[1] * j[2];
      const double fn = jv.squaredNorm();
      const Eigen::Vector4d gdet(j[3], -j[2], -j[1], j[0]);
      const double i2 = 1 / (det * det), i3 = i2 / det, i4 = i2 * i2;
      const Eigen::Vector4d grad_j = t.area * (2 * jv * (1 + i2) - 2 * fn * i3 * gdet);
      Eigen::Matrix4d hdet = Eigen::Matrix4d::Zero();
      hdet(0, 3) = hdet(3, 0) = 1;
      hdet(1, 2) = hdet(2, 1) = -1;
      Eigen::Matrix4d h = 2 * (1 + i2) * Eigen::Matrix4d::Identity() -
                          4 * i3 * (jv * gdet.transpose() + gdet * jv.transpose()) +
                          6 * fn * i4 * gdet * gdet.transpose() - 2 * fn * i3 * hdet;
      h *= t.area;
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(h);
      const Eigen::Vector4d lambda = eig.eigenvalues().cwiseMax(0.0);
      h = eig.eigenvectors() * lambda.asDiagonal() * eig.eigenvectors().transpose();
      // vec(J) = B q for the face's six dofs (u0, v0, u1, v1, u2, v2).
      Eigen::Matrix<double, 4, 6> bm = Eigen::Matrix<double, 4, 6>::Zero();
      for (int k = 0; k < 3; ++k) {
        bm(0, 2 * k) = t.g[k].x;
        bm(1, 2 * k) = t.g[k].y;
        bm(2, 2 * k + 1) = t.g[k].x;
        bm(3, 2 * k + 1) = t.g[k].y;
      }
      const Eigen::Matrix<double, 6, 6> hq = bm.transpose() * h * bm;
      const Eigen::Matrix<double, 6, 1> gq = bm.transpose() * grad_j;
      const Face& face = cut.uv_faces[f];
      for (int a = 0; a < 6; ++a) {
        const int ra = 2 * face[a / 2] + a % 2;
        grad[ra] += gq[a];
        diag_scale = std::max(diag_scale, hq(a, a));
        for (int b = 0; b < 6; ++b) trip.emplace_back(ra, 2 * face[b / 2] + b % 2, hq(a, b));
      }
    }
    barrier(uv, &grad, &trip);
    // A tiny ridge removes the translation (and clamped) null space.
    for (int i = 0; i < 2 * n; ++i) trip.emplace_back(i, i, 1e-9 * diag_scale + 1e-300);
    hessian.setFromTriplets(trip.begin(), trip.end());
    solver.compute(hessian);
    if (solver.info() != Eigen::Success)
      return absl::InternalError("symmetric Dirichlet: factorisation failed");
    const Eigen::VectorXd step = -solver.solve(grad);
    if (!step.allFinite()) return absl::InternalError("symmetric Dirichlet: solve failed");
    const double slope = grad.dot(step);
    if (!(slope < 0)) {
      result.termination = "converged";
      break;
    }
    std::vector<Vec2> d(n);
    for (int i = 0; i < n; ++i) d[i] = {step[2 * i], step[2 * i + 1]};
    // Largest step before any face reaches zero area: det(J + t Jd) = a + b t + c t^2.
    double t_max = std::numeric_limits<double>::infinity();
    for (size_t f = 0; f < nf; ++f) {
      if (tris[f].area <= 0) continue;
      const auto j = face_jacobian(uv, f);
      const auto k = face_jacobian(d, f);
      const double a = j[0] * j[3] - j[1] * j[2];
      const double b = j[0] * k[3] + k[0] * j[3] - j[1] * k[2] - k[1] * j[2];
      const double c = k[0] * k[3] - k[1] * k[2];
      double root = std::numeric_limits<double>::infinity();
      if (std::abs(c) <= 1e-14 * std::abs(b)) {
        if (b < 0) root = -a / b;
      } else {
        const double disc = b * b - 4 * a * c;
        if (disc >= 0) {
          const double sq = std::sqrt(disc);
          const double q = -0.5 * (b + (b >= 0 ? sq : -sq));
          for (const double r : {q / c, a / q})
            if (r > 0 && std::isfinite(r)) root = std::min(root, r);
        }
      }
      t_max = std::min(t_max, root);
    }
    double alpha = std::min(1.0, 0.9 * t_max);
    std::vector<Vec2> next(n);
    double next_energy = energy;
    bool accepted = false;
    bool blocked = false;  // shortened because of the boundary: not a sign of convergence
    for (int trial = 0; trial < 60 && alpha > 1e-12; ++trial, alpha *= 0.5) {
      for (int i = 0; i < n; ++i) next[i] = uv[i] + alpha * d[i];
      next_energy = full_energy(next);
      if (!(next_energy <= energy + 1e-4 * alpha * slope)) continue;
      if (count_boundary_crossings(next, boundary) != 0) {
        ++result.crossing_backtracks;
        blocked = true;
        continue;
      }
      accepted = true;
      break;
    }
    if (!accepted) {
      result.termination = "line search";
      break;
    }
    uv.swap(next);
    const double decrease = energy - next_energy;
    energy = next_energy;
    result.iterations = iter + 1;
    if (!blocked && decrease <= settings.refine_relative_tolerance * energy) {
      result.termination = "converged";
      break;
    }
  }
  result.energy = energy;
  result.uv = std::move(uv);
  return result;
}

}  // namespace scanrig::pelt_detail
