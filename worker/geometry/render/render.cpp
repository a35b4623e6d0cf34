#include "render/render.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"

namespace scanrig {
namespace {

struct CameraBasis {
  Vec3 right, up, forward;  // forward points from the eye into the scene
};

CameraBasis camera_basis(const Camera& camera) {
  CameraBasis b;
  b.forward = normalized(camera.target - camera.eye);
  b.right = normalized(cross(b.forward, camera.up));
  if (squared_norm(b.right) == 0) {  // looking along `up`: pick any perpendicular
    b.right =
        normalized(cross(b.forward, std::abs(b.forward.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 0, 1}));
  }
  b.up = cross(b.right, b.forward);
  return b;
}

// Screen-space vertex: pixel coordinates, view depth, and the perspective weight 1/depth.
struct ScreenVertex {
  double x, y, depth, inv_w;
};

ScreenVertex to_screen(const Camera& camera, const CameraBasis& b, int width, int height,
                       Vec3 world) {
  const Vec3 d = world - camera.eye;
  const double vx = dot(d, b.right), vy = dot(d, b.up), depth = dot(d, b.forward);
  const double aspect = static_cast<double>(width) / height;
  double nx, ny, inv_w;
  if (camera.kind == Camera::Kind::kPerspective) {
    const double t = std::tan(0.5 * camera.vertical_fov_rad);
    nx = vx / (depth * t * aspect);
    ny = vy / (depth * t);
    inv_w = 1.0 / depth;
  } else {
    const double half = 0.5 * camera.ortho_height_m;
    nx = vx / (half * aspect);
    ny = vy / half;
    inv_w = 1.0;
  }
  return {0.5 * (nx + 1.0) * width, 0.5 * (1.0 - ny) * height, depth, inv_w};
}

double edge(double ax, double ay, double bx, double by, double px, double py) {
  return (bx - ax) * (py - ay) - (by - ay) * (px - ax);
}

// Top-left rule for a triangle of positive area in y-down pixel coordinates: a pixel centre
// exactly on an edge belongs to the triangle only if the edge is a top or a left edge.
bool owns_edge(double ax, double ay, double bx, double by) {
  const double dx = bx - ax, dy = by - ay;
  return dy < 0 || (dy == 0 && dx > 0);
}

// Bilinear sample of an 8-bit image at chart position uv (v up, row 0 at the top), clamped.
Vec3 sample_rgb(const Image& image, Vec2 uv) {
  const double x = std::clamp(uv.x * image.width - 0.5, 0.0, image.width - 1.0);
  const double y = std::clamp((1.0 - uv.y) * image.height - 0.5, 0.0, image.height - 1.0);
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const int x1 = std::min(x0 + 1, image.width - 1), y1 = std::min(y0 + 1, image.height - 1);
  const double fx = x - x0, fy = y - y0;
  auto rgb = [&](int px, int py) {
    const Rgba8 c = image.at(px, py);
    return Vec3{c.r / 255.0, c.g / 255.0, c.b / 255.0};
  };
  return (1 - fy) * ((1 - fx) * rgb(x0, y0) + fx * rgb(x1, y0)) +
         fy * ((1 - fx) * rgb(x0, y1) + fx * rgb(x1, y1));
}

StatusOr<Image> render_impl(const std::vector<const TriangleMesh*>& meshes,
                            const NormalMapping* mapping, const Camera& camera,
                            const RenderSettings& settings, RenderReport* report);

uint8_t to_byte(double v) {
  return static_cast<uint8_t>(std::clamp(std::lround(v * 255.0), 0l, 255l));
}

}  // namespace

Status RenderSettings::validate() const {
  if (width < 1 || height < 1 || width > 16384 || height > 16384) {
    return absl::InvalidArgumentError(
        absl::StrCat("image size ", width, " x ", height, " is outside [1, 16384]^2"));
  }
  if (!(ambient >= 0 && ambient <= 1)) {
    return absl::InvalidArgumentError("ambient must be in [0, 1]");
  }
  if (!is_finite(light_direction) || squared_norm(light_direction) == 0) {
    return absl::InvalidArgumentError("light_direction must be a finite non-zero vector");
  }
  return absl::OkStatus();
}

Camera frame_bounds(const Bounds& bounds, Vec3 view_direction, Camera::Kind kind, double aspect,
                    double margin) {
  Camera camera;
  camera.kind = kind;
  const Vec3 dir = normalized(view_direction);
  const Vec3 center = bounds.empty() ? Vec3{} : bounds.center();
  const double radius = std::max(0.5 * bounds.diagonal(), 1e-3) * (1.0 + margin);
  camera.target = center;
  camera.up = std::abs(dir.y) > 0.99 ? Vec3{0, 0, -1} : Vec3{0, 1, 0};
  const double fit = aspect >= 1 ? radius : radius / aspect;  // half height that fits the box
  if (kind == Camera::Kind::kOrthographic) {
    camera.ortho_height_m = 2.0 * fit;
    camera.eye = center - 3.0 * radius * dir;
  } else {
    const double distance_m = fit / std::sin(0.5 * camera.vertical_fov_rad);
    camera.eye = center - distance_m * dir;
  }
  camera.near_m = 1e-3;
  camera.far_m = 10.0 * (radius + norm(camera.eye - center));
  return camera;
}

Vec3 project_to_pixel(const Camera& camera, int width, int height, Vec3 world) {
  const ScreenVertex s = to_screen(camera, camera_basis(camera), width, height, world);
  return {s.x, s.y, s.depth};
}

StatusOr<Image> render_mesh(const TriangleMesh& mesh, const Camera& camera,
                            const RenderSettings& settings, RenderReport* report) {
  return render_meshes({&mesh}, camera, settings, report);
}

StatusOr<Image> render_mesh(const TriangleMesh& mesh, const NormalMapping& mapping,
                            const Camera& camera, const RenderSettings& settings,
                            RenderReport* report) {
  if (!mapping.normal_map || mapping.normal_map->width < 1 || mapping.normal_map->height < 1 ||
      mapping.normal_map->pixels.size() !=
          size_t(mapping.normal_map->width) * mapping.normal_map->height) {
    return absl::InvalidArgumentError("a normal mapping needs a non-empty normal map");
  }
  if (mapping.tangents.size() != mesh.positions.size() ||
      mesh.normals.size() != mesh.positions.size() || mesh.uv_faces.size() != mesh.faces.size()) {
    return absl::InvalidArgumentError(
        "a normal-mapped mesh needs one tangent and one normal per vertex and a UV chart");
  }
  for (const Face& f : mesh.uv_faces) {
    for (int k = 0; k < 3; ++k) {
      if (f[k] < 0 || f[k] >= static_cast<int32_t>(mesh.uvs.size())) {
        return absl::InvalidArgumentError("a UV face has an index out of range");
      }
    }
  }
  return render_impl({&mesh}, &mapping, camera, settings, report);
}

StatusOr<Image> render_meshes(const std::vector<const TriangleMesh*>& meshes, const Camera& camera,
                              const RenderSettings& settings, RenderReport* report) {
  return render_impl(meshes, nullptr, camera, settings, report);
}

namespace {

StatusOr<Image> render_impl(const std::vector<const TriangleMesh*>& meshes,
                            const NormalMapping* mapping, const Camera& camera,
                            const RenderSettings& settings, RenderReport* report) {
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  if (!is_finite(camera.eye) || !is_finite(camera.target) ||
      squared_norm(camera.target - camera.eye) == 0) {
    return absl::InvalidArgumentError("the camera's eye and target must be finite and distinct");
  }
  if (camera.kind == Camera::Kind::kPerspective &&
      !(camera.vertical_fov_rad > 0 && camera.vertical_fov_rad < 3.1)) {
    return absl::InvalidArgumentError("vertical_fov_rad must be in (0, 3.1)");
  }
  if (camera.kind == Camera::Kind::kOrthographic && !(camera.ortho_height_m > 0)) {
    return absl::InvalidArgumentError("ortho_height_m must be positive");
  }
  const int W = settings.width, H = settings.height;
  Image image(W, H, settings.background);
  std::vector<double> zbuffer(size_t(W) * H, std::numeric_limits<double>::infinity());
  const CameraBasis basis = camera_basis(camera);
  const Vec3 light = normalized(settings.light_direction);
  // The light is given camera-relative (x right, y up, z towards the viewer).
  const Vec3 to_light_world =
      -(light.x * basis.right + light.y * basis.up - light.z * basis.forward);
  RenderReport rep;

  auto shade = [&](Vec3 normal_world, Vec3 rgb) {
    if (settings.shading == RenderSettings::Shading::kUnlit) return rgb;
    double lambert = dot(normalized(normal_world), to_light_world);
    lambert = settings.two_sided ? std::abs(lambert) : std::max(0.0, lambert);
    const double k = settings.ambient + (1.0 - settings.ambient) * lambert;
    return k * rgb;
  };
  const Vec3 base{settings.base_color.r / 255.0, settings.base_color.g / 255.0,
                  settings.base_color.b / 255.0};

  for (size_t mi = 0; mi < meshes.size(); ++mi) {
    const TriangleMesh& mesh = *meshes[mi];
    const int n = mesh.vertex_count();
    for (int i = 0; i < n; ++i) {
      if (!is_finite(mesh.positions[i])) {
        return absl::InvalidArgumentError(
            absl::StrCat("mesh ", mi, ": vertex ", i, " has a non-finite position"));
      }
    }
    const bool colors = settings.use_vertex_colors && mesh.has_colors() &&
                        mesh.colors.size() == mesh.positions.size();
    const bool smooth = settings.shading == RenderSettings::Shading::kLambert &&
                        mesh.normals.size() == mesh.positions.size();
    const bool mapped = smooth && mapping != nullptr;
    std::vector<ScreenVertex> sv(n);
    for (int i = 0; i < n; ++i) sv[i] = to_screen(camera, basis, W, H, mesh.positions[i]);
    for (int f = 0; f < mesh.face_count(); ++f) {
      Face face = mesh.faces[f];
      for (int k = 0; k < 3; ++k) {
        if (face[k] < 0 || face[k] >= n) {
          return absl::InvalidArgumentError(
              absl::StrCat("mesh ", mi, ": face ", f, " has a vertex index out of range"));
        }
      }
      const ScreenVertex* v[3] = {&sv[face[0]], &sv[face[1]], &sv[face[2]]};
      bool clipped = false;
      for (int k = 0; k < 3; ++k) {
        clipped |= v[k]->depth < camera.near_m || v[k]->depth > camera.far_m;
      }
      if (clipped) {
        ++rep.triangles_clipped;
        continue;
      }
      double area = edge(v[0]->x, v[0]->y, v[1]->x, v[1]->y, v[2]->x, v[2]->y);
      if (area == 0) continue;
      if (area < 0) {  // both orientations are drawn; make the edge functions positive inside
        std::swap(v[1], v[2]);
        std::swap(face[1], face[2]);
        area = -area;
      }
      ++rep.triangles_drawn;
      const Vec3 p0 = mesh.positions[face[0]], p1 = mesh.positions[face[1]],
                 p2 = mesh.positions[face[2]];
      const Vec3 face_normal = cross(p1 - p0, p2 - p0);
      Vec3 c[3];
      for (int k = 0; k < 3; ++k) {
        const Rgba8 col = colors ? mesh.colors[face[k]] : settings.base_color;
        c[k] = colors ? Vec3{col.r / 255.0, col.g / 255.0, col.b / 255.0} : base;
      }
      const int x0 =
          std::max(0, static_cast<int>(std::floor(std::min({v[0]->x, v[1]->x, v[2]->x}) - 0.5)));
      const int x1 =
          std::min(W - 1, static_cast<int>(std::ceil(std::max({v[0]->x, v[1]->x, v[2]->x}) - 0.5)));
      const int y0 =
          std::max(0, static_cast<int>(std::floor(std::min({v[0]->y, v[1]->y, v[2]->y}) - 0.5)));
      const int y1 =
          std::min(H - 1, static_cast<int>(std::ceil(std::max({v[0]->y, v[1]->y, v[2]->y}) - 0.5)));
      const bool own12 = owns_edge(v[1]->x, v[1]->y, v[2]->x, v[2]->y);
      const bool own20 = owns_edge(v[2]->x, v[2]->y, v[0]->x, v[0]->y);
      const bool own01 = owns_edge(v[0]->x, v[0]->y, v[1]->x, v[1]->y);
      for (int y = y0; y <= y1; ++y) {
        const double py = y + 0.5;
        for (int x = x0; x <= x1; ++x) {
          const double px = x + 0.5;
          const double e0 = edge(v[1]->x, v[1]->y, v[2]->x, v[2]->y, px, py);
          const double e1 = edge(v[2]->x, v[2]->y, v[0]->x, v[0]->y, px, py);
          const double e2 = edge(v[0]->x, v[0]->y, v[1]->x, v[1]->y, px, py);
          if (e0 < 0 || e1 < 0 || e2 < 0) continue;
          if ((e0 == 0 && !own12) || (e1 == 0 && !own20) || (e2 == 0 && !own01)) continue;
          // Screen-space barycentrics, then perspective-correct ones for attributes.
          const double b0 = e0 / area, b1 = e1 / area, b2 = e2 / area;
          const double w0 = b0 * v[0]->inv_w, w1 = b1 * v[1]->inv_w, w2 = b2 * v[2]->inv_w;
          const double wsum = w0 + w1 + w2;
          const double depth = camera.kind == Camera::Kind::kPerspective
                                   ? 1.0 / wsum
                                   : b0 * v[0]->depth + b1 * v[1]->depth + b2 * v[2]->depth;
          double& z = zbuffer[size_t(y) * W + x];
          if (depth >= z) continue;
          if (z == std::numeric_limits<double>::infinity()) ++rep.pixels_covered;
          z = depth;
          const double a0 = w0 / wsum, a1 = w1 / wsum, a2 = w2 / wsum;
          const Vec3 rgb = a0 * c[0] + a1 * c[1] + a2 * c[2];
          Vec3 normal = smooth ? a0 * mesh.normals[face[0]] + a1 * mesh.normals[face[1]] +
                                     a2 * mesh.normals[face[2]]
                               : face_normal;
          if (mapped) {
            const Face& uf = mesh.uv_faces[f];
            // face[1] and face[2] may have been swapped above; the UV corners follow them.
            const bool swapped = face[1] != mesh.faces[f][1];
            const Vec2 t0 = mesh.uvs[uf[0]], t1 = mesh.uvs[uf[swapped ? 2 : 1]],
                       t2 = mesh.uvs[uf[swapped ? 1 : 2]];
            const Tangent* tg[3] = {&mapping->tangents[face[0]], &mapping->tangents[face[1]],
                                    &mapping->tangents[face[2]]};
            const Vec3 T = a0 * tg[0]->direction + a1 * tg[1]->direction + a2 * tg[2]->direction;
            const Vec3 B = tg[0]->handedness * cross(normal, T);
            const Vec3 texel =
                2.0 * sample_rgb(*mapping->normal_map, a0 * t0 + a1 * t1 + a2 * t2) - Vec3{1, 1, 1};
            normal = mapping->scale * texel.x * T + mapping->scale * texel.y * B + texel.z * normal;
          }
          const Vec3 out = shade(normal, rgb);
          image.at(x, y) = {to_byte(out.x), to_byte(out.y), to_byte(out.z), 255};
        }
      }
    }
  }
  if (report) *report = rep;
  return image;
}

}  // namespace

Rgba8 heat_color(double value, double lo, double hi) {
  if (std::isnan(value)) return {128, 128, 128, 255};
  double t = hi > lo ? (value - lo) / (hi - lo) : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  // Four linear pieces through blue, cyan, green, yellow, red.
  static const Vec3 stops[5] = {{0, 0, 1}, {0, 1, 1}, {0, 1, 0}, {1, 1, 0}, {1, 0, 0}};
  const double s = t * 4.0;
  const int i = std::min(3, static_cast<int>(s));
  const double u = s - i;
  const Vec3 c = (1.0 - u) * stops[i] + u * stops[i + 1];
  return {to_byte(c.x), to_byte(c.y), to_byte(c.z), 255};
}

std::vector<Rgba8> heat_colors(const std::vector<double>& values, double lo, double hi) {
  std::vector<Rgba8> out(values.size());
  for (size_t i = 0; i < values.size(); ++i) out[i] = heat_color(values[i], lo, hi);
  return out;
}

StatusOr<Image> grey_image(const std::vector<double>& values, int width, int height, double lo,
                           double hi, Rgba8 missing) {
  if (width < 1 || height < 1 || values.size() != size_t(width) * height) {
    return absl::InvalidArgumentError(absl::StrCat("a ", width, " x ", height, " image needs ",
                                                   int64_t(width) * height, " values, got ",
                                                   values.size()));
  }
  if (!std::isfinite(lo) || !std::isfinite(hi)) {
    return absl::InvalidArgumentError("the grey range must be finite");
  }
  Image image(width, height);
  for (size_t i = 0; i < values.size(); ++i) {
    if (std::isnan(values[i])) {
      image.pixels[i] = missing;
      continue;
    }
    const double t = hi > lo ? std::clamp((values[i] - lo) / (hi - lo), 0.0, 1.0) : 0.5;
    const uint8_t g = to_byte(t);
    image.pixels[i] = {g, g, g, 255};
  }
  return image;
}

Image concat_horizontal(const std::vector<Image>& images, Rgba8 fill) {
  int w = 0, h = 0;
  for (const Image& im : images) {
    w += im.width;
    h = std::max(h, im.height);
  }
  Image out(w, h, fill);
  int x0 = 0;
  for (const Image& im : images) {
    for (int y = 0; y < im.height; ++y)
      for (int x = 0; x < im.width; ++x) out.at(x0 + x, y) = im.at(x, y);
    x0 += im.width;
  }
  return out;
}

}  // namespace scanrig
