// The pelt layout's steps 1 and 2: the seam tree (Dijkstra on the edge graph) and the cut
// along it to a disk (mesh/pelt_uv.h).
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

#include "mesh/pelt_uv_detail.h"

namespace scanrig {
namespace {

using pelt_detail::edge_key;
using pelt_detail::uv_boundary_edges;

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

}  // namespace

Status SeamTreeSettings::validate() const {
  if (!(penalty_weight >= 0) || !std::isfinite(penalty_weight))
    return absl::InvalidArgumentError("SeamTreeSettings.penalty_weight must be finite and >= 0");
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

}  // namespace scanrig
