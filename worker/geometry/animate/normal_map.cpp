#include "animate/normal_map.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/stopwatch.h"
#include "imageio/image_file.h"
#include "map/control_surface.h"

namespace scanrig {
namespace {

uint8_t encode(double c) {
  return static_cast<uint8_t>(std::clamp(std::lround((0.5 * c + 0.5) * 255.0), 0l, 255l));
}

double displacement_at(const DisplacementImage& image, Vec2 uv) {
  const double d = sample_bilinear(image, uv);
  return std::isfinite(d) ? d : 0.0;
}

}  // namespace

ChartTriangle ChartTriangle::of(const TriangleMesh& control, int32_t face) {
  const Face& uf = control.uv_faces[face];
  const Vec2 u0 = control.uvs[uf[0]], u1 = control.uvs[uf[1]], u2 = control.uvs[uf[2]];
  // uv = u2 + a (u0 - u2) + b (u1 - u2): (a, b) = J (uv - u2).
  const Vec2 c0 = u0 - u2, c1 = u1 - u2;
  const double det = c0.x * c1.y - c1.x * c0.y;
  ChartTriangle t;
  t.origin = u2;
  if (!(std::abs(det) > 1e-300)) return t;
  t.valid = true;
  t.j00 = c1.y / det, t.j01 = -c1.x / det, t.j10 = -c0.y / det, t.j11 = c0.x / det;
  return t;
}

Status NormalMapSettings::validate() const {
  if (size < 16 || size > 8192) {
    return absl::InvalidArgumentError(
        absl::StrCat("normal map size must be in [16, 8192], got ", size));
  }
  if (dilation_texels < 0 || dilation_texels > 64) {
    return absl::InvalidArgumentError("normal map dilation_texels must be in [0, 64]");
  }
  return absl::OkStatus();
}

StatusOr<Image> bake_normal_map(const TriangleMesh& control, const std::vector<Vec3>& normals,
                                const CornerTangents& tangents, const DisplacementImage& image,
                                const NormalMapSettings& settings, NormalMapReport* report) {
  const Stopwatch watch;
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  SCANRIG_RETURN_IF_ERROR(validate_control_mesh(control));
  if (image.empty() || image.d_m.size() != size_t(image.width) * image.height) {
    return absl::InvalidArgumentError("the displacement image is empty or its size is wrong");
  }
  if (normals.size() != control.positions.size() ||
      tangents.tangents.size() != 3 * control.faces.size()) {
    return absl::InvalidArgumentError("normals or tangents do not match the control mesh");
  }
  const int W = settings.size, H = settings.size;
  Image out(W, H, Rgba8{128, 128, 255, 255});
  std::vector<uint8_t> covered(size_t(W) * H, 0);
  // One displacement texel: the scale of the finest detail the map holds.
  const double hu = 1.0 / image.width, hv = 1.0 / image.height;
  NormalMapReport rep;
  double tilt_sum = 0;
  for (int32_t f = 0; f < control.face_count(); ++f) {
    const Face& uf = control.uv_faces[f];
    const Vec2 u0 = control.uvs[uf[0]], u1 = control.uvs[uf[1]], u2 = control.uvs[uf[2]];
    const ChartTriangle chart = ChartTriangle::of(control, f);
    if (!chart.valid) continue;
    auto surface = [&](Vec2 uv) {
      const Vec2 ab = chart.barycentrics(uv);
      Vec3 pc, nc;
      control_point_and_normal(control, normals, f, ab.x, ab.y, &pc, &nc);
      return pc + displacement_at(image, uv) * nc;
    };
    const Tangent* t = &tangents.tangents[3 * size_t(f)];
    const int x0 = std::max(0, static_cast<int>(std::floor(std::min({u0.x, u1.x, u2.x}) * W)));
    const int x1 = std::min(W - 1, static_cast<int>(std::ceil(std::max({u0.x, u1.x, u2.x}) * W)));
    const int y0 =
        std::max(0, static_cast<int>(std::floor((1.0 - std::max({u0.y, u1.y, u2.y})) * H)));
    const int y1 =
        std::min(H - 1, static_cast<int>(std::ceil((1.0 - std::min({u0.y, u1.y, u2.y})) * H)));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const Vec2 uv{(x + 0.5) / W, 1.0 - (y + 0.5) / H};
        const Vec2 ab = chart.barycentrics(uv);
        const double a = ab.x, b = ab.y, c = 1.0 - a - b;
        if (a < -1e-9 || b < -1e-9 || c < -1e-9) continue;
        const Vec3 du = surface(uv + Vec2{hu, 0}) - surface(uv - Vec2{hu, 0});
        const Vec3 dv = surface(uv + Vec2{0, hv}) - surface(uv - Vec2{0, hv});
        Vec3 pc, nc;
        control_point_and_normal(control, normals, f, a, b, &pc, &nc);
        Vec3 n = normalized(cross(du, dv));
        if (!is_finite(n) || squared_norm(n) == 0) n = normalized(nc);
        if (dot(n, nc) < 0) n = -n;  // a chart triangle flipped in the plane
        const Vec3 T = a * t[0].direction + b * t[1].direction + c * t[2].direction;
        const Vec3 B = t[0].handedness * cross(nc, T);
        // n = x T + y B + z nc, by Cramer's rule.
        const double frame = dot(T, cross(B, nc));
        if (!(std::abs(frame) > 1e-300)) continue;
        Vec3 local{dot(n, cross(B, nc)) / frame, dot(T, cross(n, nc)) / frame,
                   dot(T, cross(B, n)) / frame};
        local = normalized(local);
        if (!is_finite(local)) continue;
        const size_t i = size_t(y) * W + x;
        if (!covered[i]) {
          ++rep.texels_covered;
          tilt_sum += std::acos(std::clamp(dot(n, normalized(nc)), -1.0, 1.0));
        }
        covered[i] = 1;
        out.pixels[i] = {encode(local.x), encode(local.y), encode(local.z), 255};
      }
    }
  }
  // Grow the chart's images outward: each pass gives an empty texel the mean of its filled
  // 4-neighbours.
  std::vector<uint8_t> next = covered;
  for (int pass = 0; pass < settings.dilation_texels; ++pass) {
    for (int y = 0; y < H; ++y) {
      for (int x = 0; x < W; ++x) {
        const size_t i = size_t(y) * W + x;
        if (covered[i]) continue;
        int sum[3] = {0, 0, 0}, n = 0;
        const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
        for (int k = 0; k < 4; ++k) {
          if (nx[k] < 0 || nx[k] >= W || ny[k] < 0 || ny[k] >= H) continue;
          const size_t j = size_t(ny[k]) * W + nx[k];
          if (!covered[j]) continue;
          sum[0] += out.pixels[j].r, sum[1] += out.pixels[j].g, sum[2] += out.pixels[j].b;
          ++n;
        }
        if (n == 0) continue;
        out.pixels[i] = {static_cast<uint8_t>(sum[0] / n), static_cast<uint8_t>(sum[1] / n),
                         static_cast<uint8_t>(sum[2] / n), 255};
        next[i] = 1;
      }
    }
    covered = next;
  }
  rep.mean_tilt_rad = rep.texels_covered ? tilt_sum / rep.texels_covered : 0;
  rep.seconds = watch.seconds();
  if (report) *report = rep;
  return out;
}

StatusOr<BakedNormalMap> bake_control_normal_map(const TriangleMesh& control,
                                                 const DisplacementImage& image,
                                                 const NormalMapSettings& settings) {
  SCANRIG_ASSIGN_OR_RETURN(const std::vector<Vec3> normals, control_vertex_normals(control));
  SCANRIG_ASSIGN_OR_RETURN(const CornerTangents tangents, corner_tangents(control, normals));
  BakedNormalMap out;
  SCANRIG_ASSIGN_OR_RETURN(
      out.image, bake_normal_map(control, normals, tangents, image, settings, &out.report));
  ImageBuffer buffer = ImageBuffer::make(out.image.width, out.image.height, 3, PixelType::kUint8);
  for (size_t i = 0; i < out.image.pixels.size(); ++i) {
    buffer.data[3 * i] = out.image.pixels[i].r;
    buffer.data[3 * i + 1] = out.image.pixels[i].g;
    buffer.data[3 * i + 2] = out.image.pixels[i].b;
  }
  SCANRIG_ASSIGN_OR_RETURN(out.png, encode_image(".png", buffer));
  return out;
}

}  // namespace scanrig
