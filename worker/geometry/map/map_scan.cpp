#include "map/map_scan.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <thread>

#include "core/parallel.h"
#include "core/stopwatch.h"
#include "map/chart_raster.h"
#include "map/normal_volume.h"
#include "mesh/validate.h"

namespace scanrig {
namespace {

using map_internal::raster_triangle;

// Accumulates d per texel (sum and weight) so that texels two triangles both claim (shared
// edges, folds) get the average.
struct Accumulation {
  int width = 0, height = 0;
  std::vector<float> sum, weight;
};

// Optional restriction of a rasterisation to a control face's UV triangle grown by about 1.5
// texels: the seam passes extrapolate a scan triangle into one side's chart and must not write
// over other parts of the chart.
struct FaceMask {
  Vec2 q[3];
  double area2;
  double margin[3];  // in barycentric units, per corner
};

FaceMask make_mask(const Vec2 q[3]) {
  FaceMask m{{q[0], q[1], q[2]}, cross(q[1] - q[0], q[2] - q[0]), {0, 0, 0}};
  for (int k = 0; k < 3; ++k) {
    const double edge = norm(q[(k + 2) % 3] - q[(k + 1) % 3]);
    const double height = edge > 0 ? std::abs(m.area2) / edge : 0;
    m.margin[k] = height > 0 ? 1.5 / height : 0;
  }
  return m;
}

bool mask_contains(const FaceMask& m, Vec2 x) {
  if (m.area2 == 0) return false;
  const double l0 = cross(m.q[1] - x, m.q[2] - x) / m.area2;
  const double l1 = cross(m.q[2] - x, m.q[0] - x) / m.area2;
  const double l2 = 1 - l0 - l1;
  return l0 >= -m.margin[0] && l1 >= -m.margin[1] && l2 >= -m.margin[2];
}

// Push-pull hole filling (Gortler et al. 1996): average the covered texels down a pyramid,
// then fill every uncovered texel from the (bilinearly sampled) coarser level.
void push_pull(std::vector<float>& value, std::vector<float> weight, int width, int height) {
  struct Level {
    int w, h;
    std::vector<float> v, wt;
  };
  std::vector<Level> levels;
  levels.push_back({width, height, value, std::move(weight)});
  while (levels.back().w > 1 || levels.back().h > 1) {
    const Level& f = levels.back();
    Level c{(f.w + 1) / 2, (f.h + 1) / 2, {}, {}};
    c.v.assign(static_cast<size_t>(c.w) * c.h, 0.f);
    c.wt.assign(c.v.size(), 0.f);
    for (int y = 0; y < f.h; ++y) {
      for (int x = 0; x < f.w; ++x) {
        const size_t i = static_cast<size_t>(y) * f.w + x;
        if (f.wt[i] <= 0) continue;
        const size_t j = static_cast<size_t>(y / 2) * c.w + x / 2;
        c.v[j] += f.v[i] * f.wt[i];
        c.wt[j] += f.wt[i];
      }
    }
    for (size_t j = 0; j < c.v.size(); ++j) {
      if (c.wt[j] > 0) {
        c.v[j] /= c.wt[j];
        c.wt[j] = std::min(c.wt[j], 1.f);
      }
    }
    levels.push_back(std::move(c));
  }
  for (int l = static_cast<int>(levels.size()) - 2; l >= 0; --l) {
    Level& f = levels[l];
    const Level& c = levels[l + 1];
    for (int y = 0; y < f.h; ++y) {
      for (int x = 0; x < f.w; ++x) {
        const size_t i = static_cast<size_t>(y) * f.w + x;
        if (f.wt[i] > 0) continue;
        // Centre of fine texel x in coarse texel coordinates: (x + 0.5) / 2 - 0.5.
        const double cx = std::clamp((x + 0.5) / 2 - 0.5, 0.0, c.w - 1.0);
        const double cy = std::clamp((y + 0.5) / 2 - 0.5, 0.0, c.h - 1.0);
        const int ix = std::min(static_cast<int>(cx), c.w - 1),
                  iy = std::min(static_cast<int>(cy), c.h - 1);
        const int jx = std::min(ix + 1, c.w - 1), jy = std::min(iy + 1, c.h - 1);
        const double fx = cx - ix, fy = cy - iy;
        auto at = [&](int xx, int yy) { return c.v[static_cast<size_t>(yy) * c.w + xx]; };
        f.v[i] = static_cast<float>((1 - fy) * ((1 - fx) * at(ix, iy) + fx * at(jx, iy)) +
                                    fy * ((1 - fx) * at(ix, jy) + fx * at(jx, jy)));
      }
    }
  }
  value = std::move(levels[0].v);
}

bool uv_connected(const TriangleMesh& control, int32_t f, int32_t g) {
  if (f == g) return true;
  const Face& a = control.uv_faces[f];
  const Face& b = control.uv_faces[g];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (a[i] == b[j]) return true;
  return false;
}

}  // namespace

StatusOr<MapResult> map_scan(const TriangleMesh& control, const TriangleMesh& scan,
                             const MapSettings& settings, const StageControl& control_flow) {
  const Stopwatch total;
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  SCANRIG_RETURN_IF_ERROR(validate_control_mesh(control));
  SCANRIG_RETURN_IF_ERROR(annotate(validate_mesh(scan), "scan"));
  const int threads = settings.threads > 0
                          ? settings.threads
                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  MapResult result;
  MapReport& report = result.report;
  report.scan_vertices = scan.vertex_count();
  report.scan_triangles = scan.face_count();

  control_flow.report("map", 0.0, "normal-volume index");
  Stopwatch phase;
  SCANRIG_ASSIGN_OR_RETURN(
      NormalVolumeMapper mapper,
      NormalVolumeMapper::build(control, settings.max_distance_m, settings.fold_tolerance_m));
  report.seconds_index = phase.seconds();
  const std::vector<Vec3>& normals = mapper.normals();

  // 1. Every scan vertex into the normal volume (Eq. 19).
  phase = Stopwatch();
  result.scan_coordinates.resize(scan.positions.size());
  std::vector<uint8_t> solutions(scan.positions.size(), 0);
  constexpr int64_t kChunk = 4096;
  std::atomic<bool> stopped{false};
  parallel_chunks((scan.vertex_count() + kChunk - 1) / kChunk, threads, [&](int64_t c) {
    if (stopped || control_flow.cancelled()) {
      stopped = true;
      return;
    }
    const int64_t end = std::min<int64_t>(scan.vertex_count(), (c + 1) * kChunk);
    for (int64_t v = c * kChunk; v < end; ++v) {
      const NormalVolumeMapping m = mapper.map(scan.positions[v]);
      result.scan_coordinates[v] = m.coordinates;
      solutions[v] = static_cast<uint8_t>(std::min(m.solutions, 255));
    }
  });
  if (stopped) return absl::CancelledError("map: cancelled");
  double dmin = 1e300, dmax = -1e300, sum_abs = 0;
  for (size_t v = 0; v < solutions.size(); ++v) {
    if (solutions[v] == 0) {
      ++report.unmapped_vertices;
      continue;
    }
    ++report.mapped_vertices;
    if (solutions[v] > 1) ++report.folded_vertices;
    const double d = result.scan_coordinates[v].d;
    dmin = std::min(dmin, d);
    dmax = std::max(dmax, d);
    sum_abs += std::abs(d);
  }
  double scan_area = 0, unmapped_area = 0, folded_area = 0;
  for (const Face& f : scan.faces) {
    const double third_area = norm(cross(scan.positions[f[1]] - scan.positions[f[0]],
                                         scan.positions[f[2]] - scan.positions[f[0]])) /
                              6.0;
    scan_area += 3 * third_area;
    for (const int32_t v : f) {
      if (solutions[v] == 0) unmapped_area += third_area;
      if (solutions[v] > 1) folded_area += third_area;
    }
  }
  if (scan_area > 0) {
    report.unmapped_area_fraction = unmapped_area / scan_area;
    report.folded_area_fraction = folded_area / scan_area;
  }
  if (report.mapped_vertices == 0) {
    return absl::FailedPreconditionError(
        "map: no scan vertex lies within max_distance_m = " +
        std::to_string(settings.max_distance_m) +
        " m of the control surface (is the control mesh fitted to this scan?)");
  }
  report.d_min_m = dmin;
  report.d_max_m = dmax;
  report.mean_abs_d_m = sum_abs / static_cast<double>(report.mapped_vertices);
  report.seconds_mapping = phase.seconds();
  control_flow.report("map", 0.5, "rasterising");

  // 2. Rasterise the scan's triangles in the chart (Fig. 9).
  phase = Stopwatch();
  const int W = settings.resolution, H = settings.resolution;
  DisplacementImage& image = result.image;
  image.width = W;
  image.height = H;
  auto to_texel = [&](Vec2 uv) { return uv_to_texel(W, H, uv); };
  Accumulation acc{W, H, std::vector<float>(static_cast<size_t>(W) * H, 0.f),
                   std::vector<float>(static_cast<size_t>(W) * H, 0.f)};
  auto write = [&](int x, int y, double d) {
    const size_t i = static_cast<size_t>(y) * W + x;
    acc.sum[i] += static_cast<float>(d);
    acc.weight[i] += 1.f;
  };
  for (int32_t fi = 0; fi < scan.face_count(); ++fi) {
    const Face& f = scan.faces[fi];
    const NormalVolumeCoordinates m[3] = {result.scan_coordinates[f[0]],
                                          result.scan_coordinates[f[1]],
                                          result.scan_coordinates[f[2]]};
    if (!m[0].valid() || !m[1].valid() || !m[2].valid()) {
      ++report.skipped_triangles;
      continue;
    }
    const bool one_side = uv_connected(control, m[0].face, m[1].face) &&
                          uv_connected(control, m[1].face, m[2].face) &&
                          uv_connected(control, m[0].face, m[2].face);
    if (one_side) {
      Vec2 P[3];
      for (int k = 0; k < 3; ++k) P[k] = to_texel(chart_point(control, m[k].face, m[k].a, m[k].b));
      raster_triangle(P, W, H, [&](int x, int y, double l0, double l1, double l2) {
        write(x, y, l0 * m[0].d + l1 * m[1].d + l2 * m[2].d);
      });
      ++report.rasterised_triangles;
      continue;
    }
    // Across a seam: once per control face involved, with all three vertices expressed in that
    // face's (extended) normal-volume coordinates, restricted to that face's chart triangle.
    ++report.seam_split_triangles;
    int32_t done[3] = {-1, -1, -1};
    for (int k = 0; k < 3; ++k) {
      const int32_t face = m[k].face;
      if (face == done[0] || face == done[1]) continue;
      done[k] = face;
      NormalVolumeCoordinates local[3];
      bool ok = true;
      for (int j = 0; j < 3 && ok; ++j) {
        if (m[j].face == face) {
          local[j] = m[j];
          continue;
        }
        NormalVolumeCoordinates sol[3];
        const int ns = solve_normal_volume_face(control, normals, face, scan.positions[f[j]],
                                                2 * settings.max_distance_m, sol);
        ok = ns > 0;
        for (int s = 0; s < ns; ++s) {
          if (s == 0 || std::abs(sol[s].d - m[j].d) < std::abs(local[j].d - m[j].d))
            local[j] = sol[s];
        }
      }
      if (!ok) continue;
      const Face& uvf = control.uv_faces[face];
      const Vec2 q[3] = {to_texel(control.uvs[uvf[0]]), to_texel(control.uvs[uvf[1]]),
                         to_texel(control.uvs[uvf[2]])};
      const FaceMask mask = make_mask(q);
      Vec2 P[3];
      for (int j = 0; j < 3; ++j)
        P[j] = to_texel(chart_point(control, face, local[j].a, local[j].b));
      raster_triangle(P, W, H, [&](int x, int y, double l0, double l1, double l2) {
        if (mask_contains(mask, {static_cast<double>(x), static_cast<double>(y)})) {
          write(x, y, l0 * local[0].d + l1 * local[1].d + l2 * local[2].d);
        }
      });
    }
  }
  // The chart itself, to report coverage over texels that matter.
  std::vector<uint8_t> chart(static_cast<size_t>(W) * H, 0);
  for (int32_t fi = 0; fi < control.face_count(); ++fi) {
    const Face& uvf = control.uv_faces[fi];
    const Vec2 P[3] = {to_texel(control.uvs[uvf[0]]), to_texel(control.uvs[uvf[1]]),
                       to_texel(control.uvs[uvf[2]])};
    raster_triangle(P, W, H, [&](int x, int y, double, double, double) {
      chart[static_cast<size_t>(y) * W + x] = 1;
    });
  }
  result.covered.assign(static_cast<size_t>(W) * H, 0);
  image.d_m.assign(static_cast<size_t>(W) * H, 0.f);
  for (size_t i = 0; i < image.d_m.size(); ++i) {
    if (acc.weight[i] > 0) {
      image.d_m[i] = acc.sum[i] / acc.weight[i];
      acc.weight[i] = 1.f;
      result.covered[i] = 1;
    }
    if (chart[i]) {
      ++report.chart_texels;
      if (result.covered[i]) ++report.covered_chart_texels;
    }
  }
  report.covered_fraction = report.chart_texels > 0
                                ? static_cast<double>(report.covered_chart_texels) /
                                      static_cast<double>(report.chart_texels)
                                : 0.0;
  report.seconds_raster = phase.seconds();
  if (control_flow.cancelled()) return absl::CancelledError("map: cancelled");

  // 3. Fill the rest.
  phase = Stopwatch();
  if (settings.fill_holes) push_pull(image.d_m, std::move(acc.weight), W, H);
  report.seconds_fill = phase.seconds();

  quantise(image);  // sets offset / scale / e; the float values stay as they are
  report.quantisation_scale_m = image.scale_m;
  report.quantisation_error_m = image.quantisation_error_m;
  report.seconds_total = total.seconds();
  control_flow.report("map", 1.0);
  spdlog::debug("map: {}", format_map_report(report));
  return result;
}

std::string format_map_report(const MapReport& r) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "%lld/%lld vertices mapped, %lld unmapped (%.2f %% of the area), %lld folded; "
                "%lld triangles "
                "rasterised, %lld split at seams, %lld skipped; chart coverage %.2f %%; d in "
                "[%.3f, %.3f] mm; e = %.4f mm; %.3f s",
                static_cast<long long>(r.mapped_vertices), static_cast<long long>(r.scan_vertices),
                static_cast<long long>(r.unmapped_vertices), 100 * r.unmapped_area_fraction,
                static_cast<long long>(r.folded_vertices),
                static_cast<long long>(r.rasterised_triangles),
                static_cast<long long>(r.seam_split_triangles),
                static_cast<long long>(r.skipped_triangles), 100 * r.covered_fraction,
                r.d_min_m * 1e3, r.d_max_m * 1e3, r.quantisation_error_m * 1e3, r.seconds_total);
  return buf;
}

}  // namespace scanrig
