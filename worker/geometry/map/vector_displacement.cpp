#include "map/vector_displacement.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <string>
#include <thread>

#include "core/parallel.h"
#include "core/stopwatch.h"
#include "map/chart_raster.h"
#include "map/control_surface.h"

namespace scanrig {
namespace {

// Which control point each texel centre is: (face, a, b), face -1 outside the chart.
struct TexelOwner {
  int32_t face = -1;
  float a = 0, b = 0;
};

// Rasterises the control's UV triangles: every texel centre inside one gets its face and
// barycentrics. A centre on an edge shared by two faces goes to the later face; both give the
// same control point.
std::vector<TexelOwner> rasterise_chart(const TriangleMesh& control, const DisplacementImage& img) {
  std::vector<TexelOwner> owner(static_cast<size_t>(img.width) * img.height);
  for (int32_t f = 0; f < control.face_count(); ++f) {
    const Face& uf = control.uv_faces[f];
    const Vec2 P[3] = {uv_to_texel(img, control.uvs[uf[0]]), uv_to_texel(img, control.uvs[uf[1]]),
                       uv_to_texel(img, control.uvs[uf[2]])};
    map_internal::raster_triangle(P, img.width, img.height,
                                  [&](int x, int y, double l0, double l1, double) {
                                    owner[static_cast<size_t>(y) * img.width + x] = {
                                        f, static_cast<float>(l0), static_cast<float>(l1)};
                                  });
  }
  return owner;
}

// Texels outside the chart are read by bilinear samples near its edges: two rings of them take
// the mean of their inside neighbours, so that a sample there gets the frame offsets of the face
// it lies in rather than the bare scalar value along an unknown normal.
void dilate_outside(const std::vector<TexelOwner>& owner, VectorDisplacementImage* image) {
  const int w = image->width, h = image->height;
  std::vector<uint8_t> known(owner.size());
  for (size_t i = 0; i < owner.size(); ++i) known[i] = owner[i].face >= 0;
  for (int ring = 0; ring < 2; ++ring) {
    std::vector<size_t> filled;
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const size_t i = static_cast<size_t>(y) * w + x;
        if (known[i]) continue;
        float sum[3] = {0, 0, 0};
        int n = 0;
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dx = -1; dx <= 1; ++dx) {
            const int nx = x + dx, ny = y + dy;
            if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
            const size_t j = static_cast<size_t>(ny) * w + nx;
            if (!known[j]) continue;
            for (int c = 0; c < 3; ++c) sum[c] += image->tbn_m[3 * j + c];
            ++n;
          }
        }
        if (n == 0) continue;
        for (int c = 0; c < 3; ++c) image->tbn_m[3 * i + c] = sum[c] / static_cast<float>(n);
        filled.push_back(i);
      }
    }
    for (size_t i : filled) known[i] = 1;
  }
}

}  // namespace

Vec3 sample_bilinear(const VectorDisplacementImage& image, Vec2 uv) {
  if (image.empty()) return {};
  const BilinearTaps t = bilinear_taps(image.width, image.height, uv);
  auto at = [&](int px, int py) {
    const float* v = &image.tbn_m[3 * (static_cast<size_t>(py) * image.width + px)];
    return Vec3{v[0], v[1], v[2]};
  };
  const Vec3 top = (1 - t.fx) * at(t.x0, t.y0) + t.fx * at(t.x1, t.y0);
  const Vec3 bottom = (1 - t.fx) * at(t.x0, t.y1) + t.fx * at(t.x1, t.y1);
  return (1 - t.fy) * top + t.fy * bottom;
}

ControlFrame control_frame(const TriangleMesh& control, const std::vector<Vec3>& normals,
                           int32_t face, double a, double b) {
  Vec3 pc, nc;
  control_point_and_normal(control, normals, face, a, b, &pc, &nc);
  const double len = norm(nc);
  ControlFrame frame;
  frame.n = len > 1e-20 ? nc / len : Vec3{0, 0, 1};
  // The face's dP/du from its corners' positions and chart positions.
  const Face& f = control.faces[face];
  const Face& uf = control.uv_faces[face];
  const Vec3 e1 = control.positions[f[1]] - control.positions[f[0]];
  const Vec3 e2 = control.positions[f[2]] - control.positions[f[0]];
  const Vec2 d1 = control.uvs[uf[1]] - control.uvs[uf[0]];
  const Vec2 d2 = control.uvs[uf[2]] - control.uvs[uf[0]];
  const double det = d1.x * d2.y - d2.x * d1.y;
  Vec3 t = std::abs(det) > 1e-20 ? (d2.y * e1 - d1.y * e2) / det : e1;
  t = t - dot(t, frame.n) * frame.n;
  if (!(norm(t) > 1e-20)) {
    // A chart direction along the normal (a degenerate face): any perpendicular will do.
    t = std::abs(frame.n.x) < 0.9 ? cross(frame.n, Vec3{1, 0, 0}) : cross(frame.n, Vec3{0, 1, 0});
  }
  frame.t = t / norm(t);
  frame.b = cross(frame.n, frame.t);
  return frame;
}

StatusOr<VectorDisplacementImage> bake_vector_displacement(
    const TriangleMesh& control, const DisplacementImage& scalar,
    const ClosestScanPoint& closest_on_scan, const VectorDisplacementSettings& settings,
    VectorDisplacementReport* report) {
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  SCANRIG_RETURN_IF_ERROR(validate_control_mesh(control));
  if (scalar.empty() || scalar.d_m.size() != static_cast<size_t>(scalar.width) * scalar.height) {
    return absl::InvalidArgumentError(
        "vector displacement: the scalar displacement image is empty or inconsistent");
  }
  if (!closest_on_scan) {
    return absl::InvalidArgumentError("vector displacement: no closest-point query of the scan");
  }
  const Stopwatch watch;
  SCANRIG_ASSIGN_OR_RETURN(const std::vector<Vec3> normals, control_vertex_normals(control));
  const std::vector<TexelOwner> owner = rasterise_chart(control, scalar);

  VectorDisplacementImage out;
  out.width = scalar.width;
  out.height = scalar.height;
  out.tbn_m.assign(3 * owner.size(), 0.0f);
  std::atomic<int64_t> chart{0}, snapped{0}, unreached{0};
  std::atomic<int64_t> moved_um{0};  // summed in micrometres: an integer atomic
  const int threads = settings.threads > 0
                          ? settings.threads
                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  parallel_chunks(out.height, threads, [&](int64_t y) {
    int64_t n_chart = 0, n_snapped = 0, n_unreached = 0, um = 0;
    for (int x = 0; x < out.width; ++x) {
      const size_t i = static_cast<size_t>(y) * out.width + x;
      float* v = &out.tbn_m[3 * i];
      const double d = scalar.d_m[i];
      const TexelOwner& o = owner[i];
      if (o.face < 0) {
        v[2] = static_cast<float>(d);  // outside the chart: replaced by dilate_outside
        continue;
      }
      ++n_chart;
      Vec3 pc, nc;
      control_point_and_normal(control, normals, o.face, o.a, o.b, &pc, &nc);
      const ControlFrame frame = control_frame(control, normals, o.face, o.a, o.b);
      const Vec3 q = pc + d * nc;  // the scalar map's point
      Vec3 offset = q - pc;
      Vec3 hit;
      if (closest_on_scan(q, settings.snap_from_m, &hit)) {
        // Within snap_from_m: the scalar map holds the surface here.
      } else if (closest_on_scan(q, settings.max_move_m, &hit)) {
        offset = hit - pc;
        ++n_snapped;
        um += std::llround(1e6 * norm(hit - q));
      } else {
        ++n_unreached;
      }
      v[0] = static_cast<float>(dot(offset, frame.t));
      v[1] = static_cast<float>(dot(offset, frame.b));
      v[2] = static_cast<float>(dot(offset, nc) / dot(nc, nc));  // d along nc, as the scalar map
    }
    chart += n_chart;
    snapped += n_snapped;
    unreached += n_unreached;
    moved_um += um;
  });
  dilate_outside(owner, &out);
  if (report != nullptr) {
    report->chart_texels = chart;
    report->snapped_texels = snapped;
    report->unreached_texels = unreached;
    report->mean_move_m = snapped > 0 ? 1e-6 * static_cast<double>(moved_um) / snapped : 0;
    report->seconds = watch.seconds();
  }
  return out;
}

}  // namespace scanrig
