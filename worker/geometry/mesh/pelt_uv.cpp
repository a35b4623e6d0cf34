#include "mesh/pelt_uv.h"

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

namespace scanrig {
namespace {

constexpr double kPi = 3.14159265358979323846;

uint64_t edge_key(int32_t a, int32_t b) {
  if (a > b) std::swap(a, b);
  return (static_cast<uint64_t>(static_cast<uint32_t>(a)) << 32) | static_cast<uint32_t>(b);
}

Vec2 perp(Vec2 a) { return {-a.y, a.x}; }

// Vertex adjacency with edge lengths.
std::vector<std::vector<std::pair<int32_t, double>>> edge_graph(const TriangleMesh& mesh) {
  std::vector<std::vector<std::pair<int32_t, double>>> adj(mesh.positions.size());
  std::unordered_set<uint64_t> seen;
  for (const Face& f : mesh.faces) {
    for (int k = 0; k < 3; ++k) {
      const int32_t a = f[k], b = f[(k + 1) % 3];
      if (!seen.insert(edge_key(a, b)).second) continue;
      const double len = distance(mesh.positions[a], mesh.positions[b]);
      adj[a].push_back({b, len});
      adj[b].push_back({a, len});
    }
  }
  return adj;
}

// Dijkstra from `source` until a vertex with is_target(v) is settled; returns the path from the
// source to that vertex (both included), or empty if none is reachable.
std::vector<int32_t> shortest_path_to(
    const std::vector<std::vector<std::pair<int32_t, double>>>& adj,
    const std::vector<double>& penalty, double weight, int32_t source,
    const std::function<bool(int32_t)>& is_target) {
  const size_t n = adj.size();
  std::vector<double> dist(n, std::numeric_limits<double>::infinity());
  std::vector<int32_t> prev(n, -1);
  using Item = std::pair<double, int32_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
  dist[source] = 0;
  queue.push({0.0, source});
  while (!queue.empty()) {
    const auto [d, v] = queue.top();
    queue.pop();
    if (d > dist[v]) continue;
    if (is_target(v)) {
      std::vector<int32_t> path;
      for (int32_t x = v; x != -1; x = prev[x]) path.push_back(x);
      std::reverse(path.begin(), path.end());
      return path;
    }
    for (const auto& [w, len] : adj[v]) {
      const double p = penalty.empty() ? 0.0 : 0.5 * (penalty[v] + penalty[w]);
      const double nd = d + len * (1.0 + weight * p);
      if (nd < dist[w]) {
        dist[w] = nd;
        prev[w] = v;
        queue.push({nd, w});
      }
    }
  }
  return {};
}

// A triangle in its own plane: p0 = (0,0), p1 on +x, p2 above. Keeps lengths and angles.
std::array<Vec2, 3> local_triangle(Vec3 a, Vec3 b, Vec3 c) {
  const Vec3 e1 = b - a, e2 = c - a;
  const double l1 = norm(e1);
  if (l1 <= 0) return {Vec2{}, Vec2{}, Vec2{}};
  const Vec3 x = e1 / l1;
  const double px = dot(e2, x);
  const double py = norm(cross(x, e2));
  return {Vec2{0, 0}, Vec2{l1, 0}, Vec2{px, py}};
}

double signed_area(Vec2 a, Vec2 b, Vec2 c) { return 0.5 * cross(b - a, c - a); }

struct Triangle2 {
  std::array<Vec2, 3> g;  // gradients of the barycentric basis functions
  double area = 0;
  std::array<Vec2, 3> p;  // local isometric coordinates
};

std::vector<Triangle2> local_triangles(const TriangleMesh& mesh) {
  std::vector<Triangle2> tris(mesh.faces.size());
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    const Face& face = mesh.faces[f];
    Triangle2& t = tris[f];
    t.p = local_triangle(mesh.positions[face[0]], mesh.positions[face[1]], mesh.positions[face[2]]);
    t.area = signed_area(t.p[0], t.p[1], t.p[2]);
    if (t.area <= 0) continue;  // degenerate: contributes nothing
    for (int k = 0; k < 3; ++k) {
      t.g[k] = (1.0 / (2.0 * t.area)) * perp(t.p[(k + 2) % 3] - t.p[(k + 1) % 3]);
    }
  }
  return tris;
}

// 2x2 singular values of J = [[a, b], [c, d]] (closed form).
std::pair<double, double> singular_values(double a, double b, double c, double d) {
  const double e = 0.5 * (a + d), f = 0.5 * (a - d), g = 0.5 * (c + b), h = 0.5 * (c - b);
  const double q = std::sqrt(e * e + h * h), r = std::sqrt(f * f + g * g);
  return {q + r, std::abs(q - r)};
}

// Jacobian of the map from the local triangle to UV.
std::array<double, 4> jacobian(const Triangle2& t, const std::array<Vec2, 3>& q) {
  std::array<double, 4> j{0, 0, 0, 0};
  for (int k = 0; k < 3; ++k) {
    j[0] += q[k].x * t.g[k].x;
    j[1] += q[k].x * t.g[k].y;
    j[2] += q[k].y * t.g[k].x;
    j[3] += q[k].y * t.g[k].y;
  }
  return j;
}

bool segments_cross(Vec2 a, Vec2 b, Vec2 c, Vec2 d) {
  const double o1 = cross(b - a, c - a), o2 = cross(b - a, d - a);
  const double o3 = cross(d - c, a - c), o4 = cross(d - c, b - c);
  return ((o1 > 0 && o2 < 0) || (o1 < 0 && o2 > 0)) && ((o3 > 0 && o4 < 0) || (o3 < 0 && o4 > 0));
}

// Boundary half-edges of a UV indexing (edges used by one face only).
std::vector<Edge> uv_boundary_edges(const std::vector<Face>& uv_faces) {
  std::unordered_map<uint64_t, int> count;
  for (const Face& f : uv_faces)
    for (int k = 0; k < 3; ++k) ++count[edge_key(f[k], f[(k + 1) % 3])];
  std::vector<Edge> out;
  for (const Face& f : uv_faces)
    for (int k = 0; k < 3; ++k)
      if (count[edge_key(f[k], f[(k + 1) % 3])] == 1) out.push_back({f[k], f[(k + 1) % 3]});
  return out;
}

int count_boundary_crossings(const std::vector<Vec2>& uv, const std::vector<Edge>& boundary) {
  const size_t n = boundary.size();
  std::vector<std::array<double, 4>> box(n);
  for (size_t i = 0; i < n; ++i) {
    const Vec2 a = uv[boundary[i][0]], b = uv[boundary[i][1]];
    box[i] = {std::min(a.x, b.x), std::max(a.x, b.x), std::min(a.y, b.y), std::max(a.y, b.y)};
  }
  int crossings = 0;
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = i + 1; j < n; ++j) {
      const Edge& e = boundary[i];
      const Edge& f = boundary[j];
      if (e[0] == f[0] || e[0] == f[1] || e[1] == f[0] || e[1] == f[1]) continue;
      if (box[i][1] < box[j][0] || box[j][1] < box[i][0] || box[i][3] < box[j][2] ||
          box[j][3] < box[i][2])
        continue;
      if (segments_cross(uv[e[0]], uv[e[1]], uv[f[0]], uv[f[1]])) ++crossings;
    }
  }
  return crossings;
}

int count_flips(const std::vector<Vec2>& uv, const std::vector<Face>& uv_faces) {
  int flips = 0;
  for (const Face& f : uv_faces)
    if (!(signed_area(uv[f[0]], uv[f[1]], uv[f[2]]) > 0)) ++flips;
  return flips;
}

UvChartStats chart_stats(const std::vector<Triangle2>& tris, const std::vector<Vec2>& uv,
                         const std::vector<Face>& uv_faces) {
  UvChartStats stats;
  // Charts: union-find over UV vertices through faces.
  std::vector<int32_t> parent(uv.size());
  std::iota(parent.begin(), parent.end(), 0);
  std::function<int32_t(int32_t)> find = [&](int32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::vector<char> used(uv.size(), 0);
  for (const Face& f : uv_faces) {
    for (int k = 0; k < 3; ++k) used[f[k]] = 1;
    parent[find(f[1])] = find(f[0]);
    parent[find(f[2])] = find(f[0]);
  }
  for (size_t i = 0; i < uv.size(); ++i)
    if (used[i] && find(static_cast<int32_t>(i)) == static_cast<int32_t>(i)) ++stats.chart_count;
  stats.flipped_triangles = count_flips(uv, uv_faces);
  stats.boundary_crossings = count_boundary_crossings(uv, uv_boundary_edges(uv_faces));

  double area_3d = 0, area_uv = 0;
  for (size_t f = 0; f < uv_faces.size(); ++f) {
    area_3d += tris[f].area;
    area_uv += std::abs(signed_area(uv[uv_faces[f][0]], uv[uv_faces[f][1]], uv[uv_faces[f][2]]));
  }
  stats.uv_area_fraction = area_uv;
  if (area_3d <= 0 || area_uv <= 0) return stats;
  const double scale = std::sqrt(area_3d / area_uv);
  double sum = 0;
  for (size_t f = 0; f < uv_faces.size(); ++f) {
    if (tris[f].area <= 0) continue;
    const std::array<Vec2, 3> q{scale * uv[uv_faces[f][0]], scale * uv[uv_faces[f][1]],
                                scale * uv[uv_faces[f][2]]};
    const auto j = jacobian(tris[f], q);
    const auto [s1, s2] = singular_values(j[0], j[1], j[2], j[3]);
    const double det = j[0] * j[3] - j[1] * j[2];
    const double stretch =
        det > 0 && s2 > 0 ? std::max(s1, 1.0 / s2) : std::numeric_limits<double>::infinity();
    sum += tris[f].area * stretch;
    stats.max_stretch = std::max(stats.max_stretch, stretch);
  }
  stats.mean_stretch = sum / area_3d;
  return stats;
}

using SpMat = Eigen::SparseMatrix<double>;
using Triplets = std::vector<Eigen::Triplet<double>>;

// The gradient-form Laplacian K = sum_t A_t g_i . g_j (the cotangent Laplacian), UV-indexed.
void add_laplacian(const std::vector<Triangle2>& tris, const std::vector<Face>& uv_faces,
                   int offset, Triplets* out) {
  for (size_t f = 0; f < uv_faces.size(); ++f) {
    const Triangle2& t = tris[f];
    if (t.area <= 0) continue;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        out->emplace_back(offset + uv_faces[f][i], offset + uv_faces[f][j],
                          t.area * dot(t.g[i], t.g[j]));
  }
}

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

bool injective(const std::vector<Vec2>& uv, const CutMesh& cut, const std::vector<Edge>& boundary) {
  return count_flips(uv, cut.uv_faces) == 0 && count_boundary_crossings(uv, boundary) == 0;
}

struct ArapResult {
  std::vector<Vec2> uv;
  int iterations = 0;
  int guarded_steps = 0;
  int best_iteration = 0;   // the iterate returned (the best injective one)
  int final_crossings = 0;  // boundary crossings of the last iterate
  bool valid = false;       // some iterate was injective
  std::string termination;
  double energy = 0;
};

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

struct RefineResult {
  std::vector<Vec2> uv;
  int iterations = 0;
  int crossing_backtracks = 0;  // steps shortened because the boundary would cross itself
  std::string termination;
  double energy = 0;
};

// Symmetric Dirichlet energy of one face, A * (|J|^2 + |J^-1|^2) = A |J|^2 (1 + 1/det^2); +inf
// for a flipped or degenerate UV triangle (the barrier that keeps the map locally injective).
double sd_face_energy(const Triangle2& t, const std::array<double, 4>& j) {
  const double det = j[0] * j[3] - j[1] * j[2];
  if (!(det > 0)) return std::numeric_limits<double>::infinity();
  const double f = j[0] * j[0] + j[1] * j[1] + j[2] * j[2] + j[3] * j[3];
  return t.area * f * (1 + 1 / (det * det));
}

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

// Rotates the chart to the smallest square bounding box and fits it into [m, 1-m]^2.
void pack_unit_square(const std::vector<int32_t>& boundary_loop, double margin,
                      std::vector<Vec2>* uv) {
  double best_side = std::numeric_limits<double>::infinity(), best_angle = 0;
  for (int deg = 0; deg < 180; ++deg) {
    const double a = deg * kPi / 180, c = std::cos(a), s = std::sin(a);
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (int32_t v : boundary_loop) {
      const Vec2 p = (*uv)[v];
      const double x = c * p.x - s * p.y, y = s * p.x + c * p.y;
      x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
    }
    const double side = std::max(x1 - x0, y1 - y0);
    if (side < best_side) best_side = side, best_angle = a;
  }
  const double c = std::cos(best_angle), s = std::sin(best_angle);
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (Vec2& p : *uv) {
    p = {c * p.x - s * p.y, s * p.x + c * p.y};
    x0 = std::min(x0, p.x), x1 = std::max(x1, p.x), y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
  }
  const double scale = (1 - 2 * margin) / std::max(x1 - x0, y1 - y0);
  const Vec2 centre{0.5 * (x0 + x1), 0.5 * (y0 + y1)};
  for (Vec2& p : *uv) p = Vec2{0.5, 0.5} + scale * (p - centre);
}

}  // namespace

Status SeamTreeSettings::validate() const {
  if (!(penalty_weight >= 0) || !std::isfinite(penalty_weight))
    return absl::InvalidArgumentError("SeamTreeSettings.penalty_weight must be finite and >= 0");
  return absl::OkStatus();
}

Status PeltSettings::validate() const {
  if (arap_iterations < 0)
    return absl::InvalidArgumentError("PeltSettings.arap_iterations must be >= 0");
  if (!(arap_relative_tolerance >= 0))
    return absl::InvalidArgumentError("PeltSettings.arap_relative_tolerance must be >= 0");
  if (!(min_step > 0 && min_step <= 1))
    return absl::InvalidArgumentError("PeltSettings.min_step must be in (0, 1]");
  if (refine_iterations < 0)
    return absl::InvalidArgumentError("PeltSettings.refine_iterations must be >= 0");
  if (!(refine_relative_tolerance >= 0))
    return absl::InvalidArgumentError("PeltSettings.refine_relative_tolerance must be >= 0");
  if (!(boundary_barrier_fraction >= 0 && boundary_barrier_fraction <= 10))
    return absl::InvalidArgumentError("PeltSettings.boundary_barrier_fraction must be in [0, 10]");
  if (!(margin >= 0 && margin < 0.25))
    return absl::InvalidArgumentError("PeltSettings.margin must be in [0, 0.25)");
  return absl::OkStatus();
}

StatusOr<std::vector<Edge>> seam_tree(const TriangleMesh& mesh, std::array<int32_t, 2> trunk,
                                      const std::vector<int32_t>& branches,
                                      const std::vector<double>& vertex_penalty,
                                      const SeamTreeSettings& settings) {
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  const int32_t n = mesh.vertex_count();
  auto in_range = [&](int32_t v) { return v >= 0 && v < n; };
  if (!in_range(trunk[0]) || !in_range(trunk[1]) || trunk[0] == trunk[1])
    return absl::InvalidArgumentError(
        absl::StrCat("seam_tree: trunk end points ", trunk[0], ", ", trunk[1],
                     " must be two different vertices in [0, ", n, ")"));
  for (int32_t b : branches)
    if (!in_range(b))
      return absl::InvalidArgumentError(
          absl::StrCat("seam_tree: branch vertex ", b, " is out of range [0, ", n, ")"));
  if (!vertex_penalty.empty()) {
    if (vertex_penalty.size() != mesh.positions.size())
      return absl::InvalidArgumentError(
          absl::StrCat("seam_tree: ", vertex_penalty.size(), " penalties for ", n, " vertices"));
    for (double p : vertex_penalty)
      if (!(p >= 0 && p <= 1))
        return absl::InvalidArgumentError("seam_tree: vertex penalties must be in [0, 1]");
  }
  const auto adj = edge_graph(mesh);
  std::vector<char> on_tree(n, 0);
  std::vector<Edge> edges;
  auto add_path = [&](const std::vector<int32_t>& path) {
    for (size_t i = 0; i + 1 < path.size(); ++i) edges.push_back({path[i], path[i + 1]});
    for (int32_t v : path) on_tree[v] = 1;
  };
  const int32_t target = trunk[1];
  auto trunk_path = shortest_path_to(adj, vertex_penalty, settings.penalty_weight, trunk[0],
                                     [&](int32_t v) { return v == target; });
  if (trunk_path.empty())
    return absl::FailedPreconditionError(
        absl::StrCat("seam_tree: vertex ", trunk[1], " is not connected to vertex ", trunk[0]));
  add_path(trunk_path);
  for (int32_t b : branches) {
    if (on_tree[b]) continue;
    auto path = shortest_path_to(adj, vertex_penalty, settings.penalty_weight, b,
                                 [&](int32_t v) { return on_tree[v] != 0; });
    if (path.empty())
      return absl::FailedPreconditionError(
          absl::StrCat("seam_tree: branch vertex ", b, " is not connected to the seam tree"));
    add_path(path);
  }
  return edges;
}

StatusOr<CutMesh> cut_along_seams(const TriangleMesh& mesh, const std::vector<Edge>& seams) {
  const size_t nf = mesh.faces.size();
  if (nf == 0) return absl::InvalidArgumentError("cut_along_seams: the mesh has no faces");
  // Edge -> the (face, local edge) pairs using it.
  std::unordered_map<uint64_t, std::vector<std::pair<int32_t, int>>> uses;
  for (size_t f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k)
      uses[edge_key(mesh.faces[f][k], mesh.faces[f][(k + 1) % 3])].push_back(
          {static_cast<int32_t>(f), k});
  std::unordered_set<uint64_t> seam_set;
  for (const Edge& e : seams) {
    if (!uses.count(edge_key(e[0], e[1])))
      return absl::InvalidArgumentError(
          absl::StrCat("cut_along_seams: seam (", e[0], ", ", e[1], ") is not a mesh edge"));
    seam_set.insert(edge_key(e[0], e[1]));
  }
  std::vector<int32_t> parent(3 * nf);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  auto unite = [&](int32_t a, int32_t b) { parent[find(a)] = find(b); };
  for (const auto& [key, list] : uses) {
    if (list.size() != 2) {
      const auto [f, k] = list[0];
      return absl::FailedPreconditionError(absl::StrCat(
          "cut_along_seams: edge (", mesh.faces[f][k], ", ", mesh.faces[f][(k + 1) % 3], ") has ",
          list.size(), " faces; the mesh must be closed and edge-manifold"));
    }
    if (seam_set.count(key)) continue;
    const auto [f1, k1] = list[0];
    const auto [f2, k2] = list[1];
    // Corner of vertex a in f1 joins the corner of a in f2, and likewise for b.
    const int32_t a = mesh.faces[f1][k1];
    if (mesh.faces[f2][(k2 + 1) % 3] != a)
      return absl::FailedPreconditionError(
          "cut_along_seams: neighbouring faces are inconsistently oriented");
    unite(3 * f1 + k1, 3 * f2 + (k2 + 1) % 3);
    unite(3 * f1 + (k1 + 1) % 3, 3 * f2 + k2);
  }
  CutMesh cut;
  std::unordered_map<int32_t, int32_t> class_id;
  cut.uv_faces.resize(nf);
  for (size_t f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      const int32_t root = find(static_cast<int32_t>(3 * f + k));
      auto [it, inserted] = class_id.try_emplace(root, static_cast<int32_t>(class_id.size()));
      if (inserted) cut.uv_vertex_to_vertex.push_back(mesh.faces[f][k]);
      cut.uv_faces[f][k] = it->second;
    }
  }
  std::unordered_set<uint64_t> uv_edges;
  for (const Face& f : cut.uv_faces)
    for (int k = 0; k < 3; ++k) uv_edges.insert(edge_key(f[k], f[(k + 1) % 3]));
  cut.euler_characteristic = static_cast<int>(cut.uv_vertex_to_vertex.size()) -
                             static_cast<int>(uv_edges.size()) + static_cast<int>(nf);
  const std::vector<Edge> boundary = uv_boundary_edges(cut.uv_faces);
  if (boundary.empty())
    return absl::InvalidArgumentError("cut_along_seams: the seams do not open the surface");
  std::unordered_map<int32_t, int32_t> next;
  for (const Edge& e : boundary)
    if (!next.emplace(e[0], e[1]).second)
      return absl::FailedPreconditionError(
          absl::StrCat("cut_along_seams: UV vertex of mesh vertex ", cut.uv_vertex_to_vertex[e[0]],
                       " is on the boundary twice (a non-manifold vertex or a seam cycle)"));
  int32_t v = boundary[0][0];
  do {
    cut.boundary_loop.push_back(v);
    auto it = next.find(v);
    if (it == next.end()) return absl::InternalError("cut_along_seams: open boundary chain");
    v = it->second;
  } while (v != boundary[0][0] && cut.boundary_loop.size() <= boundary.size());
  if (cut.boundary_loop.size() != boundary.size())
    return absl::FailedPreconditionError(absl::StrCat(
        "cut_along_seams: the cut surface has more than one boundary loop (", boundary.size(),
        " boundary edges, the first loop has ", cut.boundary_loop.size(),
        "); the seams must form one tree on a closed surface"));
  if (cut.euler_characteristic != 1)
    return absl::FailedPreconditionError(absl::StrCat(
        "cut_along_seams: the cut surface has Euler characteristic ", cut.euler_characteristic,
        ", not 1 (a disk); the mesh must be genus 0 and the seams a tree"));
  return cut;
}

StatusOr<PeltReport> flatten_disk(const TriangleMesh& mesh, const CutMesh& cut,
                                  std::vector<Vec2>* uvs, const PeltSettings& settings) {
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  const auto start = std::chrono::steady_clock::now();
  if (cut.uv_faces.size() != mesh.faces.size() || cut.boundary_loop.size() < 3)
    return absl::InvalidArgumentError("flatten_disk: the cut does not match the mesh");
  const std::vector<Triangle2> tris = local_triangles(mesh);
  const std::vector<Edge> boundary = uv_boundary_edges(cut.uv_faces);

  struct Candidate {
    std::string method;
    ArapResult arap;
    UvChartStats stats;
    int refine_iterations = 0;
    std::string refine_termination = "not run";
    int crossing_backtracks = 0;
  };
  std::vector<Candidate> candidates;
  std::string notes;
  auto try_start = [&](const std::string& name, StatusOr<std::vector<Vec2>> init) -> Status {
    if (!init.ok()) {
      notes += name + ": " + std::string(init.status().message()) + "; ";
      return absl::OkStatus();
    }
    std::vector<Vec2> uv = *std::move(init);
    // A start mirrored by the solver would make every face look flipped.
    double total = 0;
    for (const Face& f : cut.uv_faces) total += signed_area(uv[f[0]], uv[f[1]], uv[f[2]]);
    if (total < 0)
      for (Vec2& p : uv) p.x = -p.x;
    if (!injective(uv, cut, boundary))
      notes +=
          absl::StrCat(name, " start is not injective (", count_flips(uv, cut.uv_faces), " flips, ",
                       count_boundary_crossings(uv, boundary), " boundary crossings); ");
    // Guarded ARAP never adds a flip but can stall against a near-degenerate triangle; plain
    // ARAP often unfolds a start's flips and overlaps. Both keep their best injective iterate.
    for (const bool guard : {true, false}) {
      const std::string label = name + (guard ? "+arap" : "+arap(unguarded)");
      SCANRIG_ASSIGN_OR_RETURN(ArapResult r, arap(tris, cut, uv, settings, guard));
      if (r.final_crossings > 0)
        notes += absl::StrCat(label, " ends with ", r.final_crossings, " boundary crossings after ",
                              r.iterations, " iterations (kept ", r.best_iteration, "); ");
      if (!r.valid) {
        notes += label + " found no injective iterate; ";
        continue;
      }
      Candidate c{label, std::move(r), {}, 0, "not run", 0};
      c.stats = chart_stats(tris, c.arap.uv, cut.uv_faces);
      candidates.push_back(std::move(c));
    }
    return absl::OkStatus();
  };
  SCANRIG_RETURN_IF_ERROR(try_start("lscm", lscm(mesh, cut, tris)));
  SCANRIG_RETURN_IF_ERROR(try_start("tutte", tutte(mesh, cut)));
  if (candidates.empty())
    return absl::InternalError("flatten_disk: no injective parameterisation (" + notes + ")");
  // Each injective ARAP result is refined by the injectivity-preserving symmetric Dirichlet
  // minimisation, which removes the concentrated stretch ARAP leaves (ARAP does not penalise
  // a collapsing triangle more than a stretched one).
  for (Candidate& c : candidates) {
    if (settings.refine_iterations == 0) break;
    StatusOr<RefineResult> r = symmetric_dirichlet(tris, cut, c.arap.uv, settings);
    if (!r.ok()) {
      notes += c.method + " refinement: " + std::string(r.status().message()) + "; ";
      continue;
    }
    UvChartStats stats = chart_stats(tris, r->uv, cut.uv_faces);
    if (stats.flipped_triangles != 0 || stats.boundary_crossings != 0) {
      notes += c.method + " refinement is not injective; ";
      continue;
    }
    c.method += "+sd";
    c.arap.uv = std::move(r->uv);
    c.refine_iterations = r->iterations;
    c.refine_termination = r->termination;
    c.crossing_backtracks = r->crossing_backtracks;
    c.stats = stats;
  }
  const Candidate* best = &candidates[0];
  for (const Candidate& c : candidates)
    if (c.stats.mean_stretch < best->stats.mean_stretch) best = &c;

  *uvs = best->arap.uv;
  pack_unit_square(cut.boundary_loop, settings.margin, uvs);
  PeltReport report;
  report.method = best->method;
  report.arap_iterations = best->arap.iterations;
  report.guarded_steps = best->arap.guarded_steps;
  report.best_iteration = best->arap.best_iteration;
  report.notes = notes;
  report.termination = best->arap.termination;
  report.arap_energy = best->arap.energy;
  report.refine_iterations = best->refine_iterations;
  report.refine_termination = best->refine_termination;
  report.crossing_backtracks = best->crossing_backtracks;
  report.stats = chart_stats(tris, *uvs, cut.uv_faces);
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (report.stats.flipped_triangles != 0 || report.stats.boundary_crossings != 0)
    return absl::InternalError("flatten_disk: the packed chart is not injective");
  return report;
}

StatusOr<PeltReport> pelt_uv(TriangleMesh* mesh, const std::vector<Edge>& seams,
                             const PeltSettings& settings) {
  SCANRIG_ASSIGN_OR_RETURN(CutMesh cut, cut_along_seams(*mesh, seams));
  std::vector<Vec2> uvs;
  SCANRIG_ASSIGN_OR_RETURN(PeltReport report, flatten_disk(*mesh, cut, &uvs, settings));
  mesh->uvs = std::move(uvs);
  mesh->uv_faces = std::move(cut.uv_faces);
  return report;
}

UvChartStats uv_chart_stats(const TriangleMesh& mesh) {
  if (!mesh.has_uvs() || mesh.uv_faces.size() != mesh.faces.size()) return {};
  for (const Face& f : mesh.uv_faces)
    for (int32_t i : f)
      if (i < 0 || i >= static_cast<int32_t>(mesh.uvs.size())) return {};
  return chart_stats(local_triangles(mesh), mesh.uvs, mesh.uv_faces);
}

}  // namespace scanrig
