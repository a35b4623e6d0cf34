// The pelt layout's two starts for ARAP: LSCM and the mean-value Tutte map (mesh/pelt_uv.h).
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

// Least-squares conformal map with two pinned boundary vertices.
StatusOr<std::vector<Vec2>> lscm(const TriangleMesh& mesh, const CutMesh& cut,
                                 const std::vector<Triangle2>& tris) {
  const int n = static_cast<int>(cut.uv_vertex_to_vertex.size());
  auto pos = [&](int32_t uvv) { return mesh.positions[cut.uv_vertex_to_vertex[uvv]]; };
  // Two far-apart boundary vertices (double sweep).
  int32_t a = cut.boundary_loop[0], b = a;
  for (int sweep = 0; sweep < 2; ++sweep) {
    double best = -1;
    int32_t far = a;
    for (int32_t v : cut.boundary_loop) {
      const double d = distance(pos(v), pos(a));
      if (d > best) best = d, far = v;
    }
    if (sweep == 0) a = far;
    b = far;
  }
  if (a == b) return absl::FailedPreconditionError("LSCM: the boundary has one vertex");
  Triplets t;
  add_laplacian(tris, cut.uv_faces, 0, &t);
  add_laplacian(tris, cut.uv_faces, n, &t);
  // Minus twice the signed-area form: A = 1/2 sum_boundary (u_i v_j - u_j v_i).
  const int m = static_cast<int>(cut.boundary_loop.size());
  for (int k = 0; k < m; ++k) {
    const int i = cut.boundary_loop[k], j = cut.boundary_loop[(k + 1) % m];
    t.emplace_back(i, n + j, -0.5);
    t.emplace_back(n + j, i, -0.5);
    t.emplace_back(j, n + i, 0.5);
    t.emplace_back(n + i, j, 0.5);
  }
  SpMat full(2 * n, 2 * n);
  full.setFromTriplets(t.begin(), t.end());
  // Reduce to free unknowns.
  std::vector<int> index(2 * n, -1);
  std::vector<double> fixed(2 * n, 0);
  const double d = distance(pos(a), pos(b));
  fixed[a] = 0, fixed[n + a] = 0, fixed[b] = d, fixed[n + b] = 0;
  int free = 0;
  for (int i = 0; i < 2 * n; ++i) {
    const int v = i % n;
    if (v != a && v != b) index[i] = free++;
  }
  Triplets rt;
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(free);
  for (int k = 0; k < full.outerSize(); ++k) {
    for (SpMat::InnerIterator it(full, k); it; ++it) {
      const int r = static_cast<int>(it.row()), c = static_cast<int>(it.col());
      if (index[r] < 0) continue;
      if (index[c] >= 0)
        rt.emplace_back(index[r], index[c], it.value());
      else
        rhs[index[r]] -= it.value() * fixed[c];
    }
  }
  SpMat reduced(free, free);
  reduced.setFromTriplets(rt.begin(), rt.end());
  Eigen::SimplicialLDLT<SpMat> solver(reduced);
  if (solver.info() != Eigen::Success) return absl::InternalError("LSCM: factorisation failed");
  const Eigen::VectorXd x = solver.solve(rhs);
  if (solver.info() != Eigen::Success || !x.allFinite())
    return absl::InternalError("LSCM: solve failed");
  std::vector<Vec2> uv(n);
  for (int v = 0; v < n; ++v) {
    uv[v].x = index[v] >= 0 ? x[index[v]] : fixed[v];
    uv[v].y = index[n + v] >= 0 ? x[index[n + v]] : fixed[n + v];
  }
  return uv;
}

// Mean-value Tutte embedding with the boundary on a circle of the boundary's length.
StatusOr<std::vector<Vec2>> tutte(const TriangleMesh& mesh, const CutMesh& cut) {
  const int n = static_cast<int>(cut.uv_vertex_to_vertex.size());
  auto pos = [&](int32_t uvv) { return mesh.positions[cut.uv_vertex_to_vertex[uvv]]; };
  const int m = static_cast<int>(cut.boundary_loop.size());
  std::vector<char> on_boundary(n, 0);
  std::vector<double> arc(m + 1, 0);
  for (int k = 0; k < m; ++k) {
    on_boundary[cut.boundary_loop[k]] = 1;
    arc[k + 1] = arc[k] + distance(pos(cut.boundary_loop[k]), pos(cut.boundary_loop[(k + 1) % m]));
  }
  const double length = arc[m];
  if (!(length > 0)) return absl::FailedPreconditionError("Tutte: boundary of zero length");
  const double radius = length / (2 * kPi);
  Triplets t;
  Eigen::VectorXd bu = Eigen::VectorXd::Zero(n), bv = Eigen::VectorXd::Zero(n);
  for (int k = 0; k < m; ++k) {
    const int v = cut.boundary_loop[k];
    const double angle = 2 * kPi * arc[k] / length;
    t.emplace_back(v, v, 1.0);
    bu[v] = radius * std::cos(angle);
    bv[v] = radius * std::sin(angle);
  }
  for (const Face& f : cut.uv_faces) {
    for (int k = 0; k < 3; ++k) {
      const int i = f[k], j = f[(k + 1) % 3], l = f[(k + 2) % 3];
      if (on_boundary[i]) continue;
      const Vec3 eij = pos(j) - pos(i), eil = pos(l) - pos(i);
      const double lij = norm(eij), lil = norm(eil);
      if (lij <= 0 || lil <= 0) continue;
      const double c = std::clamp(dot(eij, eil) / (lij * lil), -1.0, 1.0);
      const double half_tan = std::tan(0.5 * std::acos(c));
      t.emplace_back(i, j, -half_tan / lij);
      t.emplace_back(i, i, half_tan / lij);
      t.emplace_back(i, l, -half_tan / lil);
      t.emplace_back(i, i, half_tan / lil);
    }
  }
  SpMat a(n, n);
  a.setFromTriplets(t.begin(), t.end());
  Eigen::SparseLU<SpMat> solver;
  solver.analyzePattern(a);
  solver.factorize(a);
  if (solver.info() != Eigen::Success) return absl::InternalError("Tutte: factorisation failed");
  const Eigen::VectorXd u = solver.solve(bu), v = solver.solve(bv);
  if (!u.allFinite() || !v.allFinite()) return absl::InternalError("Tutte: solve failed");
  std::vector<Vec2> uv(n);
  for (int i = 0; i < n; ++i) uv[i] = {u[i], v[i]};
  return uv;
}

}  // namespace scanrig::pelt_detail
