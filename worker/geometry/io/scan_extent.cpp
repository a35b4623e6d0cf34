#include "io/scan_extent.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/percentile.h"
#include "mesh/measure.h"

namespace scanrig {
namespace {

Vec3 median_centre(const std::vector<Vec3>& positions) {
  std::vector<double> axis(positions.size());
  Vec3 c;
  for (int a = 0; a < 3; ++a) {
    for (size_t i = 0; i < positions.size(); ++i) axis[i] = positions[i][a];
    c[a] = percentile(axis, 0.5);
  }
  return c;
}

template <typename T>
void keep_entries(std::vector<T>& values, const std::vector<int32_t>& remap, int32_t kept) {
  if (values.empty()) return;
  std::vector<T> out(static_cast<size_t>(kept));
  for (size_t i = 0; i < remap.size(); ++i) {
    if (remap[i] >= 0) out[remap[i]] = values[i];
  }
  values = std::move(out);
}

// Keeps the vertices with keep[v] (their attributes follow them) and returns the old -> new
// index map (-1: removed).
std::vector<int32_t> keep_vertices(const std::vector<uint8_t>& keep, std::vector<Vec3>& positions,
                                   std::vector<Vec3>& normals, std::vector<Rgba8>& colors,
                                   std::vector<SkinInfluences>* skin,
                                   std::map<std::string, std::vector<double>>* scalars) {
  std::vector<int32_t> remap(keep.size(), -1);
  int32_t kept = 0;
  for (size_t v = 0; v < keep.size(); ++v) {
    if (keep[v]) remap[v] = kept++;
  }
  keep_entries(positions, remap, kept);
  keep_entries(normals, remap, kept);
  keep_entries(colors, remap, kept);
  if (skin) keep_entries(*skin, remap, kept);
  if (scalars) {
    for (auto& [name, values] : *scalars) keep_entries(values, remap, kept);
  }
  return remap;
}

std::string percent(int64_t part, int64_t whole) {
  return absl::StrCat(
      std::round(1e4 * static_cast<double>(part) / static_cast<double>(whole)) / 100, " %");
}

}  // namespace

StatusOr<ScanExtentReport> bound_scan_extent(Scan& scan, const ScanExtentSettings& settings) {
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  std::vector<Vec3>& positions = scan.is_mesh() ? scan.mesh.positions : scan.cloud.positions;
  ScanExtentReport report;
  if (positions.empty()) return report;
  const Vec3 centre = median_centre(positions);
  std::vector<double> distance(positions.size());
  for (size_t i = 0; i < positions.size(); ++i) distance[i] = norm(positions[i] - centre);
  report.robust_radius_m = percentile(distance, settings.radius_quantile);
  const int64_t vertices = static_cast<int64_t>(positions.size());

  std::vector<uint8_t> keep(positions.size(), 1);
  const double far_m = settings.far_outlier_factor * report.robust_radius_m;
  for (size_t i = 0; i < positions.size(); ++i) {
    if (distance[i] > far_m) {
      keep[i] = 0;
      ++report.far_outlier_vertices;
    }
  }
  const auto refuse = [&](const std::string& what) {
    return absl::InvalidArgumentError(
        absl::StrCat("the scan is not one compact subject: ", what, " (its radius, the ",
                     100 * settings.radius_quantile,
                     "th percentile of the vertices' distances from their "
                     "median, is ",
                     report.robust_radius_m, " m; settings extent.*)"));
  };
  const auto finish = [&]() -> StatusOr<ScanExtentReport> {
    report.removed_vertices = vertices - static_cast<int64_t>(positions.size());
    report.extent_m = compute_bounds(positions).diagonal();
    if (report.extent_m > settings.max_extent_m) {
      return refuse(absl::StrCat("it spans ", report.extent_m,
                                 " m (bounding-box diagonal), more "
                                 "than ",
                                 settings.max_extent_m, " m; is it in millimetres?"));
    }
    return report;
  };
  if (report.far_outlier_vertices > settings.max_cut_fraction * vertices) {
    return refuse(absl::StrCat(report.far_outlier_vertices, " of ", vertices, " vertices (",
                               percent(report.far_outlier_vertices, vertices),
                               ") lie farther than ", far_m, " m from its centre"));
  }

  if (scan.is_mesh()) {
    TriangleMesh& mesh = scan.mesh;
    const double max_edge_m = settings.max_edge_factor * report.robust_radius_m;
    const double max_edge_sq = max_edge_m * max_edge_m;
    std::vector<uint8_t> used(positions.size(), 0);
    size_t out = 0;
    for (size_t f = 0; f < mesh.faces.size(); ++f) {
      const Face& t = mesh.faces[f];
      bool keep_face = keep[t[0]] && keep[t[1]] && keep[t[2]];
      if (keep_face) {
        for (int k = 0; k < 3 && keep_face; ++k) {
          keep_face = squared_norm(positions[t[k]] - positions[t[(k + 1) % 3]]) <= max_edge_sq;
        }
        if (!keep_face) ++report.spurious_triangles;
      }
      if (!keep_face) continue;
      for (int k = 0; k < 3; ++k) used[t[k]] = 1;
      if (!mesh.uv_faces.empty()) mesh.uv_faces[out] = mesh.uv_faces[f];
      mesh.faces[out++] = t;
    }
    const int64_t triangles = static_cast<int64_t>(mesh.faces.size());
    report.removed_triangles = triangles - static_cast<int64_t>(out);
    if (report.removed_triangles > settings.max_cut_fraction * triangles) {
      return refuse(absl::StrCat(report.removed_triangles, " of ", triangles, " triangles (",
                                 percent(report.removed_triangles, triangles),
                                 ") use a vertex "
                                 "farther than ",
                                 far_m,
                                 " m from its centre or have an edge "
                                 "longer than ",
                                 max_edge_m, " m"));
    }
    mesh.faces.resize(out);
    if (!mesh.uv_faces.empty()) mesh.uv_faces.resize(out);
    if (mesh.faces.empty()) return refuse("no triangle is left after the cut");
    if (!report.cut()) return finish();  // a clean scan is left exactly as it was read
    // A vertex no kept triangle uses goes too: the cut leaves no loose vertices behind.
    keep = std::move(used);
    const std::vector<int32_t> remap =
        keep_vertices(keep, mesh.positions, mesh.normals, mesh.colors, &mesh.skin, &mesh.scalars);
    for (Face& t : mesh.faces) {
      for (int32_t& v : t) v = remap[v];
    }
  } else if (report.far_outlier_vertices > 0) {
    keep_vertices(keep, scan.cloud.positions, scan.cloud.normals, scan.cloud.colors, nullptr,
                  nullptr);
  }
  return finish();
}

}  // namespace scanrig
