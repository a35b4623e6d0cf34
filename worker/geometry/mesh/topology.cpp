#include "mesh/topology.h"

#include <algorithm>
#include <numeric>
#include <utility>

namespace scanrig {
namespace {

struct UnionFind {
  std::vector<int32_t> parent;
  explicit UnionFind(size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int32_t find(int32_t x) {
    while (parent[x] != x) {
      parent[x] = parent[parent[x]];
      x = parent[x];
    }
    return x;
  }
  void unite(int32_t a, int32_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

// Half-edges bucketed by their lower vertex (CSR): each bucket is small (about the valence),
// so sorting within buckets is linear overall and needs no hash map.
struct HalfEdgeBuckets {
  std::vector<int32_t> offsets;  // per vertex + 1
  std::vector<int32_t> halfedges;
};

HalfEdgeBuckets bucket_halfedges(const TriangleMesh& mesh) {
  const size_t n = mesh.positions.size();
  HalfEdgeBuckets b;
  b.offsets.assign(n + 1, 0);
  for (const Face& t : mesh.faces) {
    for (int k = 0; k < 3; ++k) ++b.offsets[std::min(t[k], t[(k + 1) % 3]) + 1];
  }
  for (size_t v = 0; v < n; ++v) b.offsets[v + 1] += b.offsets[v];
  b.halfedges.resize(mesh.faces.size() * 3);
  std::vector<int32_t> fill(b.offsets.begin(), b.offsets.end() - 1);
  for (int32_t f = 0; f < mesh.face_count(); ++f) {
    const Face& t = mesh.faces[f];
    for (int k = 0; k < 3; ++k) b.halfedges[fill[std::min(t[k], t[(k + 1) % 3])]++] = 3 * f + k;
  }
  return b;
}

int32_t other_end(const TriangleMesh& mesh, int32_t h, int32_t lo) {
  const Face& t = mesh.faces[h / 3];
  const int32_t a = t[h % 3], b = t[(h % 3 + 1) % 3];
  return a == lo ? b : a;
}

// Vertex -> incident faces (CSR).
void vertex_faces(const TriangleMesh& mesh, std::vector<int32_t>& offsets,
                  std::vector<int32_t>& faces) {
  const size_t n = mesh.positions.size();
  offsets.assign(n + 1, 0);
  for (const Face& t : mesh.faces)
    for (int k = 0; k < 3; ++k) ++offsets[t[k] + 1];
  for (size_t v = 0; v < n; ++v) offsets[v + 1] += offsets[v];
  faces.resize(mesh.faces.size() * 3);
  std::vector<int32_t> fill(offsets.begin(), offsets.end() - 1);
  for (int32_t f = 0; f < mesh.face_count(); ++f)
    for (int k = 0; k < 3; ++k) faces[fill[mesh.faces[f][k]]++] = f;
}

}  // namespace

EdgeTopology build_edge_topology(const TriangleMesh& mesh) {
  const HalfEdgeBuckets b = bucket_halfedges(mesh);
  EdgeTopology topo;
  topo.face_edges.resize(mesh.faces.size());
  topo.edges.reserve(mesh.faces.size() * 3 / 2 + 16);
  topo.edge_offsets.reserve(mesh.faces.size() * 3 / 2 + 17);
  topo.edge_halfedges.reserve(mesh.faces.size() * 3);
  std::vector<std::pair<int32_t, int32_t>> bucket;  // (other end, half-edge)
  const int32_t n = mesh.vertex_count();
  for (int32_t lo = 0; lo < n; ++lo) {
    bucket.clear();
    for (int32_t i = b.offsets[lo]; i < b.offsets[lo + 1]; ++i) {
      bucket.emplace_back(other_end(mesh, b.halfedges[i], lo), b.halfedges[i]);
    }
    std::sort(bucket.begin(), bucket.end());
    for (size_t i = 0; i < bucket.size();) {
      const int32_t e = static_cast<int32_t>(topo.edges.size());
      topo.edges.push_back({lo, bucket[i].first});
      topo.edge_offsets.push_back(static_cast<int32_t>(topo.edge_halfedges.size()));
      size_t j = i;
      for (; j < bucket.size() && bucket[j].first == bucket[i].first; ++j) {
        const int32_t h = bucket[j].second;
        topo.edge_halfedges.push_back(h);
        topo.face_edges[h / 3][h % 3] = e;
      }
      i = j;
    }
  }
  topo.edge_offsets.push_back(static_cast<int32_t>(topo.edge_halfedges.size()));
  return topo;
}

std::vector<Edge> unique_edges(const TriangleMesh& mesh) { return build_edge_topology(mesh).edges; }

std::vector<int32_t> boundary_edges(const EdgeTopology& topology) {
  std::vector<int32_t> out;
  for (int32_t e = 0; e < topology.edge_count(); ++e) {
    if (topology.incident_face_count(e) == 1) out.push_back(e);
  }
  return out;
}

std::vector<std::vector<int32_t>> boundary_loops(const TriangleMesh& mesh,
                                                 const EdgeTopology& topology) {
  // Boundary half-edges keyed by their start vertex (CSR).
  const std::vector<int32_t> bedges = boundary_edges(topology);
  const size_t n = mesh.positions.size();
  std::vector<int32_t> offsets(n + 1, 0);
  auto from = [&](int32_t h) { return mesh.faces[h / 3][h % 3]; };
  auto to = [&](int32_t h) { return mesh.faces[h / 3][(h % 3 + 1) % 3]; };
  for (int32_t e : bedges) ++offsets[from(topology.edge_halfedges[topology.edge_offsets[e]]) + 1];
  for (size_t v = 0; v < n; ++v) offsets[v + 1] += offsets[v];
  std::vector<int32_t> out_h(bedges.size());
  std::vector<int32_t> fill(offsets.begin(), offsets.end() - 1);
  for (int32_t e : bedges) {
    const int32_t h = topology.edge_halfedges[topology.edge_offsets[e]];
    out_h[fill[from(h)]++] = h;
  }
  std::vector<char> used(out_h.size(), 0);
  auto take_from = [&](int32_t v) -> int32_t {
    for (int32_t i = offsets[v]; i < offsets[v + 1]; ++i) {
      if (!used[i]) {
        used[i] = 1;
        return out_h[i];
      }
    }
    return -1;
  };
  std::vector<std::vector<int32_t>> loops;
  for (size_t i = 0; i < out_h.size(); ++i) {
    if (used[i]) continue;
    used[i] = 1;
    const int32_t start = from(out_h[i]);
    std::vector<int32_t> loop{start};
    int32_t v = to(out_h[i]);
    while (v != start) {
      loop.push_back(v);
      const int32_t h = take_from(v);
      if (h < 0) break;  // an open chain, only possible around non-manifold edges
      v = to(h);
    }
    loops.push_back(std::move(loop));
  }
  return loops;
}

ComponentLabels connected_components(const TriangleMesh& mesh, Connectivity connectivity) {
  ComponentLabels out;
  const int32_t nf = mesh.face_count();
  std::vector<int32_t> root(nf);
  if (connectivity == Connectivity::kSharedVertex) {
    UnionFind uf(mesh.positions.size());
    for (const Face& t : mesh.faces) {
      uf.unite(t[0], t[1]);
      uf.unite(t[0], t[2]);
    }
    for (int32_t f = 0; f < nf; ++f) root[f] = uf.find(mesh.faces[f][0]);
  } else {
    const EdgeTopology topo = build_edge_topology(mesh);
    UnionFind uf(nf);
    for (int32_t e = 0; e < topo.edge_count(); ++e) {
      const int32_t f0 = topo.edge_halfedges[topo.edge_offsets[e]] / 3;
      for (int32_t i = topo.edge_offsets[e] + 1; i < topo.edge_offsets[e + 1]; ++i) {
        uf.unite(f0, topo.edge_halfedges[i] / 3);
      }
    }
    for (int32_t f = 0; f < nf; ++f) root[f] = uf.find(f);
  }
  // Relabel roots densely in order of first face.
  std::vector<int32_t> label_of_root(std::max<size_t>(mesh.positions.size(), nf), -1);
  out.face_component.resize(nf);
  for (int32_t f = 0; f < nf; ++f) {
    int32_t& l = label_of_root[root[f]];
    if (l < 0) {
      l = out.count++;
      out.faces_per_component.push_back(0);
    }
    out.face_component[f] = l;
    ++out.faces_per_component[l];
  }
  out.vertex_component.assign(mesh.positions.size(), -1);
  for (int32_t f = 0; f < nf; ++f) {
    for (int32_t v : mesh.faces[f]) {
      if (out.vertex_component[v] < 0) out.vertex_component[v] = out.face_component[f];
    }
  }
  return out;
}

std::vector<int32_t> non_manifold_vertices(const TriangleMesh& mesh) {
  std::vector<int32_t> offsets, faces;
  vertex_faces(mesh, offsets, faces);
  std::vector<int32_t> out;
  std::vector<std::pair<int32_t, int32_t>> spokes;  // (neighbour vertex, local face index)
  std::vector<int32_t> parent;
  for (int32_t v = 0; v < mesh.vertex_count(); ++v) {
    const int32_t d = offsets[v + 1] - offsets[v];
    if (d <= 1) continue;
    spokes.clear();
    for (int32_t i = 0; i < d; ++i) {
      const Face& t = mesh.faces[faces[offsets[v] + i]];
      for (int32_t w : t) {
        if (w != v) spokes.emplace_back(w, i);
      }
    }
    std::sort(spokes.begin(), spokes.end());
    // Faces around v that share a spoke (edge v-w) are in one fan.
    parent.resize(d);
    std::iota(parent.begin(), parent.end(), 0);
    auto find = [&](int32_t x) {
      while (parent[x] != x) x = parent[x] = parent[parent[x]];
      return x;
    };
    for (size_t i = 1; i < spokes.size(); ++i) {
      if (spokes[i].first == spokes[i - 1].first) {
        const int32_t a = find(spokes[i].second), b = find(spokes[i - 1].second);
        if (a != b) parent[std::max(a, b)] = std::min(a, b);
      }
    }
    int32_t fans = 0;
    for (int32_t i = 0; i < d; ++i) fans += find(i) == i;
    if (fans > 1) out.push_back(v);
  }
  return out;
}

TopologyReport analyze_topology(const TriangleMesh& mesh) {
  TopologyReport r;
  r.vertex_count = mesh.vertex_count();
  r.face_count = mesh.face_count();
  const EdgeTopology topo = build_edge_topology(mesh);
  r.edge_count = topo.edge_count();
  std::vector<char> used(mesh.positions.size(), 0);
  for (const Face& t : mesh.faces)
    for (int32_t v : t) used[v] = 1;
  r.isolated_vertex_count = std::count(used.begin(), used.end(), 0);
  for (int32_t e = 0; e < topo.edge_count(); ++e) {
    const int32_t k = topo.incident_face_count(e);
    if (k == 1) ++r.boundary_edge_count;
    if (k > 2) ++r.non_manifold_edge_count;
    if (k == 2) {
      const int32_t h0 = topo.edge_halfedges[topo.edge_offsets[e]];
      const int32_t h1 = topo.edge_halfedges[topo.edge_offsets[e] + 1];
      // Consistent neighbours traverse a shared edge in opposite directions.
      if (mesh.faces[h0 / 3][h0 % 3] == mesh.faces[h1 / 3][h1 % 3]) {
        ++r.inconsistent_orientation_edge_count;
      }
    }
  }
  r.boundary_loop_count = static_cast<int64_t>(boundary_loops(mesh, topo).size());
  r.non_manifold_vertex_count = static_cast<int64_t>(non_manifold_vertices(mesh).size());
  r.component_count = connected_components(mesh).count;
  r.euler_characteristic = r.vertex_count - r.edge_count + r.face_count;
  const int64_t chi_used = r.euler_characteristic - r.isolated_vertex_count;
  const int64_t twice_genus = 2 * r.component_count - r.boundary_loop_count - chi_used;
  if (r.manifold() && r.consistently_oriented() && twice_genus >= 0 && twice_genus % 2 == 0) {
    r.genus = twice_genus / 2;
  }
  return r;
}

}  // namespace scanrig
