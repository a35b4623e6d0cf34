#include "mesh/subdivide.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>
#include <utility>
#include <vector>

namespace scanrig {
namespace {

SkinInfluences mix_skin(const SkinInfluences& a, const SkinInfluences& b) {
  // Up to 8 (bone, weight) pairs; merge equal bones, keep the 4 heaviest, renormalise.
  std::array<std::pair<double, int32_t>, 2 * SkinInfluences::kMaxInfluences> all{};
  int n = 0;
  auto add = [&](int32_t bone, double w) {
    if (w <= 0) return;
    for (int i = 0; i < n; ++i) {
      if (all[i].second == bone) {
        all[i].first += w;
        return;
      }
    }
    all[n++] = {w, bone};
  };
  for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
    add(a.bone[k], 0.5 * a.weight[k]);
    add(b.bone[k], 0.5 * b.weight[k]);
  }
  // Heaviest first; ties broken by bone index so the result does not depend on input order.
  // (Insertion sort by hand: at most 8 entries, and GCC 12 warns falsely on std::sort here.)
  auto before = [](const auto& x, const auto& y) {
    return x.first != y.first ? x.first > y.first : x.second < y.second;
  };
  for (int i = 1; i < n; ++i) {
    for (int j = i; j > 0 && before(all[j], all[j - 1]); --j) std::swap(all[j], all[j - 1]);
  }
  const int keep = std::min(n, SkinInfluences::kMaxInfluences);
  double sum = 0;
  for (int i = 0; i < keep; ++i) sum += all[i].first;
  SkinInfluences out;
  for (int i = 0; i < keep; ++i) {
    out.bone[i] = all[i].second;
    out.weight[i] = sum > 0 ? all[i].first / sum : 0;
  }
  return out;
}

Rgba8 mix_color(Rgba8 a, Rgba8 b) {
  auto m = [](uint8_t x, uint8_t y) { return static_cast<uint8_t>((x + y + 1) / 2); };
  return {m(a.r, b.r), m(a.g, b.g), m(a.b, b.b), m(a.a, b.a)};
}

// Edge table of the UV triangulation: for each UV face corner k, the UV edge index of
// (uv[k], uv[k+1]).
std::pair<std::vector<Edge>, std::vector<std::array<int32_t, 3>>> uv_edges(
    const TriangleMesh& mesh) {
  TriangleMesh uv_mesh;  // only faces and a vertex count matter to build_edge_topology
  uv_mesh.positions.resize(mesh.uvs.size());
  uv_mesh.faces = mesh.uv_faces;
  EdgeTopology t = build_edge_topology(uv_mesh);
  return {std::move(t.edges), std::move(t.face_edges)};
}

}  // namespace

TriangleMesh subdivide_once(const TriangleMesh& mesh, SubdivisionStep* step) {
  const EdgeTopology topo = build_edge_topology(mesh);
  const int32_t nv = mesh.vertex_count();
  const int32_t ne = topo.edge_count();
  const int32_t nf = mesh.face_count();

  TriangleMesh out;
  out.positions.reserve(nv + ne);
  out.positions = mesh.positions;
  for (const Edge& e : topo.edges) {
    out.positions.push_back(0.5 * (mesh.positions[e[0]] + mesh.positions[e[1]]));
  }
  out.faces.resize(static_cast<size_t>(nf) * 4);
  for (int32_t f = 0; f < nf; ++f) {
    const Face& t = mesh.faces[f];
    const int32_t ab = nv + topo.face_edges[f][0];
    const int32_t bc = nv + topo.face_edges[f][1];
    const int32_t ca = nv + topo.face_edges[f][2];
    out.faces[4 * f + 0] = {t[0], ab, ca};
    out.faces[4 * f + 1] = {t[1], bc, ab};
    out.faces[4 * f + 2] = {t[2], ca, bc};
    out.faces[4 * f + 3] = {ab, bc, ca};
  }

  if (mesh.has_normals()) {
    out.normals = mesh.normals;
    out.normals.reserve(nv + ne);
    for (const Edge& e : topo.edges) {
      Vec3 n = normalized(mesh.normals[e[0]] + mesh.normals[e[1]]);
      // Opposite normals (a crease folded flat) average to zero: keep one side's.
      if (squared_norm(n) == 0) n = mesh.normals[e[0]];
      out.normals.push_back(n);
    }
  }
  if (mesh.has_colors()) {
    out.colors = mesh.colors;
    out.colors.reserve(nv + ne);
    for (const Edge& e : topo.edges)
      out.colors.push_back(mix_color(mesh.colors[e[0]], mesh.colors[e[1]]));
  }
  if (mesh.has_skin()) {
    out.skin = mesh.skin;
    out.skin.reserve(nv + ne);
    for (const Edge& e : topo.edges) out.skin.push_back(mix_skin(mesh.skin[e[0]], mesh.skin[e[1]]));
  }
  for (const auto& [name, values] : mesh.scalars) {
    std::vector<double>& o = out.scalars[name];
    o.reserve(nv + ne);
    o = values;
    for (const Edge& e : topo.edges) o.push_back(0.5 * (values[e[0]] + values[e[1]]));
  }
  if (mesh.has_uvs()) {
    const auto [edges, face_edges] = uv_edges(mesh);
    const int32_t nu = static_cast<int32_t>(mesh.uvs.size());
    out.uvs = mesh.uvs;
    out.uvs.reserve(nu + edges.size());
    for (const Edge& e : edges) out.uvs.push_back(0.5 * (mesh.uvs[e[0]] + mesh.uvs[e[1]]));
    out.uv_faces.resize(static_cast<size_t>(nf) * 4);
    for (int32_t f = 0; f < nf; ++f) {
      const Face& t = mesh.uv_faces[f];
      const int32_t ab = nu + face_edges[f][0];
      const int32_t bc = nu + face_edges[f][1];
      const int32_t ca = nu + face_edges[f][2];
      out.uv_faces[4 * f + 0] = {t[0], ab, ca};
      out.uv_faces[4 * f + 1] = {t[1], bc, ab};
      out.uv_faces[4 * f + 2] = {t[2], ca, bc};
      out.uv_faces[4 * f + 3] = {ab, bc, ca};
    }
  }
  if (step) {
    step->parent_vertex_count = nv;
    step->parent_face_count = nf;
    step->edge_of_new_vertex = topo.edges;
  }
  return out;
}

TriangleMesh subdivide(const TriangleMesh& mesh, int levels, std::vector<SubdivisionStep>* steps) {
  if (steps) steps->clear();
  TriangleMesh current = mesh;
  for (int l = 0; l < levels; ++l) {
    SubdivisionStep s;
    current = subdivide_once(current, steps ? &s : nullptr);
    if (steps) steps->push_back(std::move(s));
  }
  return current;
}

// Splits face-disjoint edges (longest first) at their midpoints until the mesh has
// `target_faces` faces (even, >= the current count). Each split turns two faces into four.
int split_longest_edges(TriangleMesh* m, int64_t target_faces, std::vector<SurfacePoint>* marks,
                        const std::function<bool(int32_t, int32_t)>& splittable) {
  int splits = 0;
  m->uvs.clear();  // the scan densification does not carry the chart
  m->uv_faces.clear();
  m->scalars.clear();
  m->colors.clear();
  while (m->face_count() < target_faces) {
    const int64_t need = (target_faces - m->face_count()) / 2;
    const EdgeTopology topo = build_edge_topology(*m);
    std::vector<int32_t> order(topo.edge_count());
    std::iota(order.begin(), order.end(), 0);
    std::vector<double> len(topo.edge_count());
    for (int32_t e = 0; e < topo.edge_count(); ++e) {
      len[e] = distance(m->positions[topo.edges[e][0]], m->positions[topo.edges[e][1]]);
    }
    std::stable_sort(order.begin(), order.end(),
                     [&](int32_t a, int32_t b) { return len[a] > len[b]; });
    std::vector<char> used(m->faces.size(), 0);
    std::vector<int32_t> chosen;
    for (const int32_t e : order) {
      if (static_cast<int64_t>(chosen.size()) >= need) break;
      if (topo.incident_face_count(e) != 2) continue;
      if (splittable && !splittable(topo.edges[e][0], topo.edges[e][1])) continue;
      const int32_t f1 = topo.edge_halfedges[topo.edge_offsets[e]] / 3;
      const int32_t f2 = topo.edge_halfedges[topo.edge_offsets[e] + 1] / 3;
      if (used[f1] || used[f2]) continue;
      used[f1] = used[f2] = 1;
      chosen.push_back(e);
    }
    if (chosen.empty()) break;
    // Landmarks by face, so each split updates only its own.
    std::vector<std::vector<int>> marks_on(m->faces.size());
    if (marks != nullptr)
      for (size_t i = 0; i < marks->size(); ++i) marks_on[(*marks)[i].face].push_back(int(i));
    for (const int32_t e : chosen) {
      const int32_t a = topo.edges[e][0], b = topo.edges[e][1];
      const int32_t m_id = m->vertex_count();
      m->positions.push_back(0.5 * (m->positions[a] + m->positions[b]));
      if (m->has_normals()) m->normals.push_back(normalized(m->normals[a] + m->normals[b]));
      if (m->has_skin()) m->skin.push_back(mix_skin(m->skin[a], m->skin[b]));
      for (int s = 0; s < 2; ++s) {
        const int32_t h = topo.edge_halfedges[topo.edge_offsets[e] + s];
        const int32_t f = h / 3, k = h % 3;
        // Rotate the face so it reads (p, q, r) with p -> q the split edge.
        const Face old = m->faces[f];
        const int32_t p = old[k], q = old[(k + 1) % 3], r = old[(k + 2) % 3];
        const int32_t g = m->face_count();
        m->faces[f] = {p, m_id, r};
        m->faces.push_back({m_id, q, r});
        for (const int li : marks_on[f]) {
          SurfacePoint& sp = (*marks)[li];
          const double bp = sp.bary[k], bq = sp.bary[(k + 1) % 3], br = sp.bary[(k + 2) % 3];
          if (bp >= bq) {
            sp = {f, Vec3{bp - bq, 2 * bq, br}};
          } else {
            sp = {g, Vec3{2 * bp, bq - bp, br}};
          }
        }
        marks_on[f].clear();
      }
      ++splits;
    }
  }
  return splits;
}

}  // namespace scanrig
