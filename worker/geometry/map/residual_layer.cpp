#include "map/residual_layer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <unordered_map>

#include "absl/strings/str_cat.h"
#include "core/stopwatch.h"

namespace scanrig {
namespace {

double triangle_area(const TriangleMesh& m, const Face& f) {
  return 0.5 *
         norm(cross(m.positions[f[1]] - m.positions[f[0]], m.positions[f[2]] - m.positions[f[0]]));
}

// The faces of `scan` marked in `keep` and the vertices they use.
TriangleMesh extract(const TriangleMesh& scan, const std::vector<uint8_t>& keep) {
  TriangleMesh out;
  std::vector<int32_t> remap(scan.positions.size(), -1);
  for (int32_t f = 0; f < scan.face_count(); ++f) {
    if (!keep[f]) continue;
    Face g;
    for (int c = 0; c < 3; ++c) {
      int32_t& r = remap[scan.faces[f][c]];
      if (r < 0) {
        r = out.vertex_count();
        out.positions.push_back(scan.positions[scan.faces[f][c]]);
      }
      g[c] = r;
    }
    out.faces.push_back(g);
  }
  return out;
}

// Vertex clustering on a grid of `cell` metres: one vertex per occupied cell (the mean), faces
// that keep three distinct cells.
TriangleMesh cluster(const TriangleMesh& m, double cell) {
  std::unordered_map<uint64_t, int32_t> cells;
  std::vector<int32_t> to(m.positions.size());
  std::vector<Vec3> sum;
  std::vector<int> count;
  for (size_t v = 0; v < m.positions.size(); ++v) {
    const Vec3 p = m.positions[v];
    const auto key = [&](double x) {
      return static_cast<uint64_t>(std::floor(x / cell) + (1 << 20));
    };
    const uint64_t k = (key(p.x) << 42) | (key(p.y) << 21) | key(p.z);
    const auto [it, added] = cells.emplace(k, static_cast<int32_t>(sum.size()));
    if (added) {
      sum.push_back({});
      count.push_back(0);
    }
    to[v] = it->second;
    sum[it->second] += p;
    ++count[it->second];
  }
  TriangleMesh out;
  out.positions.resize(sum.size());
  for (size_t c = 0; c < sum.size(); ++c) out.positions[c] = sum[c] / static_cast<double>(count[c]);
  for (const Face& f : m.faces) {
    const Face g{to[f[0]], to[f[1]], to[f[2]]};
    if (g[0] != g[1] && g[1] != g[2] && g[0] != g[2]) out.faces.push_back(g);
  }
  return out;
}

// The patches (connected through shared vertices), largest first, with the bones their skin
// follows: a patch whose bones span both legs, or an arm and the torso, is surface the control
// mesh does not cover between limbs (a robe joining the legs, a cape spanning arm and torso).
// `vertex_patch` receives each vertex's patch (an index into the result).
std::vector<ResidualPatch> find_patches(const TriangleMesh& m, double scan_area,
                                        std::vector<int32_t>* vertex_patch) {
  std::vector<int32_t> parent(m.positions.size());
  std::iota(parent.begin(), parent.end(), 0);
  const auto find = [&](int32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const Face& f : m.faces) {
    parent[find(f[1])] = find(f[0]);
    parent[find(f[2])] = find(f[0]);
  }
  std::vector<int32_t> patch_of(m.positions.size(), -1);
  std::vector<ResidualPatch> patches;
  for (const Face& f : m.faces) {
    int32_t& p = patch_of[find(f[0])];
    if (p < 0) {
      p = static_cast<int32_t>(patches.size());
      patches.emplace_back();
    }
    ResidualPatch& patch = patches[p];
    ++patch.triangles;
    patch.area_fraction += scan_area > 0 ? triangle_area(m, f) / scan_area : 0;
    for (const int32_t v : f) {
      if (m.skin.empty()) continue;
      const SkinInfluences& w = m.skin[v];
      const int32_t bone =
          w.bone[std::max_element(w.weight.begin(), w.weight.end()) - w.weight.begin()];
      if (std::find(patch.bones.begin(), patch.bones.end(), bone) == patch.bones.end()) {
        patch.bones.push_back(bone);
      }
    }
  }
  for (ResidualPatch& p : patches) std::sort(p.bones.begin(), p.bones.end());
  std::vector<int32_t> order(patches.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int32_t x, int32_t y) {
    return patches[x].triangles > patches[y].triangles;
  });
  std::vector<int32_t> rank(patches.size());
  std::vector<ResidualPatch> sorted;
  for (size_t i = 0; i < order.size(); ++i) {
    rank[order[i]] = static_cast<int32_t>(i);
    sorted.push_back(std::move(patches[order[i]]));
  }
  vertex_patch->assign(m.positions.size(), -1);
  for (size_t v = 0; v < m.positions.size(); ++v) {
    const int32_t p = patch_of[find(static_cast<int32_t>(v))];
    if (p >= 0) (*vertex_patch)[v] = rank[p];
  }
  return sorted;
}

}  // namespace

StatusOr<ResidualLayer> extract_residual_layer(
    const TriangleMesh& scan, const std::vector<NormalVolumeCoordinates>& scan_coordinates,
    const TriangleMesh& control, const ResidualSettings& settings) {
  const Stopwatch watch;
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  if (scan_coordinates.size() != scan.positions.size()) {
    return absl::InvalidArgumentError(absl::StrCat("residual layer: ", scan_coordinates.size(),
                                                   " map coordinates for ", scan.positions.size(),
                                                   " scan vertices"));
  }
  if (!control.skin.empty() && control.skin.size() != control.positions.size()) {
    return absl::InvalidArgumentError(absl::StrCat("residual layer: the control mesh has ",
                                                   control.skin.size(), " skin weights for ",
                                                   control.positions.size(), " vertices"));
  }
  ResidualLayer out;
  if (!settings.enabled) return out;
  // The cut: faces with an unmapped corner, then every face touching one of their vertices.
  std::vector<uint8_t> in_cut(scan.positions.size(), 0);
  for (const Face& f : scan.faces) {
    if (!scan_coordinates[f[0]].valid() || !scan_coordinates[f[1]].valid() ||
        !scan_coordinates[f[2]].valid()) {
      in_cut[f[0]] = in_cut[f[1]] = in_cut[f[2]] = 1;
    }
  }
  std::vector<uint8_t> keep(scan.faces.size(), 0);
  double total = 0, cut = 0;
  for (int32_t f = 0; f < scan.face_count(); ++f) {
    const Face& t = scan.faces[f];
    const double a = triangle_area(scan, t);
    total += a;
    keep[f] = in_cut[t[0]] || in_cut[t[1]] || in_cut[t[2]];
    if (keep[f]) {
      cut += a;
      ++out.report.cut_triangles;
    }
  }
  out.report.area_fraction = total > 0 ? cut / total : 0;
  if (out.report.cut_triangles == 0) return out;
  TriangleMesh layer = extract(scan, keep);
  if (layer.face_count() > settings.max_triangles) {
    // A cell whose squares at two triangles each hold the budget, grown until it does.
    double cell = std::sqrt(2 * cut / static_cast<double>(settings.max_triangles));
    TriangleMesh reduced = cluster(layer, cell);
    while (reduced.face_count() > settings.max_triangles) {
      cell *= 1.25;
      reduced = cluster(layer, cell);
    }
    layer = std::move(reduced);
    out.report.cluster_cell_m = cell;
  }
  // Skin: that of the nearest control vertex.
  if (!control.skin.empty()) layer.skin.resize(layer.positions.size());
  for (size_t v = 0; v < layer.skin.size(); ++v) {
    double best = std::numeric_limits<double>::infinity();
    size_t nearest = 0;
    for (size_t c = 0; c < control.positions.size(); ++c) {
      const double d = squared_norm(layer.positions[v] - control.positions[c]);
      if (d < best) {
        best = d;
        nearest = c;
      }
    }
    layer.skin[v] = control.skin[nearest];
  }
  out.report.triangles = layer.face_count();
  out.report.vertices = layer.vertex_count();
  out.report.patches = find_patches(layer, total, &out.vertex_patch);
  out.report.components = static_cast<int64_t>(out.report.patches.size());
  out.mesh = std::move(layer);
  out.report.seconds = watch.seconds();
  return out;
}

}  // namespace scanrig
