#pragma once
// Headless software rasteriser for the pictures beside report.json: the fitted model in its
// pose, each reconstruction level, the error heat map (paper Fig. 11), the displacement map
// (Fig. 10) and animation frames (Fig. 12). No GPU, no window: a z-buffer over plain arrays.
//
// Conventions: images are row-major with row 0 at the top; pixel (x, y) covers
// [x, x+1) x [y, y+1) and is sampled at its centre. Triangles are filled with the top-left
// rule, so two triangles sharing an edge never both cover (or both miss) a pixel centre.
#include <cstdint>
#include <string>
#include <vector>

#include "core/status.h"
#include "core/vec.h"
#include "mesh/tangents.h"
#include "mesh/triangle_mesh.h"

namespace scanrig {

struct Image {
  int width = 0;
  int height = 0;
  std::vector<Rgba8> pixels;  ///< width * height, row 0 at the top

  Image() = default;
  Image(int w, int h, Rgba8 fill = {}) : width(w), height(h), pixels(size_t(w) * h, fill) {}
  Rgba8& at(int x, int y) { return pixels[size_t(y) * width + x]; }
  Rgba8 at(int x, int y) const { return pixels[size_t(y) * width + x]; }
};

struct Camera {
  enum class Kind { kOrthographic, kPerspective };
  Kind kind = Kind::kPerspective;
  Vec3 eye{0, 1, 4};              ///< m
  Vec3 target{0, 1, 0};           ///< m, the point at the image centre
  Vec3 up{0, 1, 0};               ///< world direction that appears upward in the image
  double vertical_fov_rad = 0.6;  ///< perspective: full vertical opening angle
  double ortho_height_m = 2.0;    ///< orthographic: world height the image spans
  double near_m = 0.01;           ///< triangles with a corner nearer than this are not drawn
  double far_m = 1000.0;
};

/// A camera of `kind` looking at `bounds` along `view_direction` (unit, from the eye towards
/// the scene), framing the whole box in an image of aspect width/height with `margin`
/// (fraction of the box size) around it.
Camera frame_bounds(const Bounds& bounds, Vec3 view_direction, Camera::Kind kind, double aspect,
                    double margin = 0.05);

struct RenderSettings {
  int width = 512;   ///< pixels
  int height = 512;  ///< pixels
  Rgba8 background{255, 255, 255, 255};
  enum class Shading {
    kFlat,     ///< one Lambert value per face from its geometric normal (faceting visible)
    kLambert,  ///< Lambert with the vertex normals interpolated per pixel (smooth)
    kUnlit,    ///< the colour as is, no lighting (heat maps whose colours must stay readable)
  };
  Shading shading = Shading::kLambert;
  /// Per-vertex mesh colours (heat maps) when the mesh has them; otherwise `base_color`.
  bool use_vertex_colors = true;
  Rgba8 base_color{200, 200, 205, 255};
  Vec3 light_direction{-0.3, -0.5, -1.0};  ///< direction the light travels, camera-relative:
                                           ///< x right, y up, z towards the viewer
  double ambient = 0.25;                   ///< [0,1], the floor of the Lambert term
  /// Both sides lit alike: a scan region seen from inside (a fold) is not drawn black.
  bool two_sided = true;

  Status validate() const;
};

/// Statistics of one render (for tests and logs).
struct RenderReport {
  int64_t triangles_drawn = 0;
  int64_t triangles_clipped = 0;  ///< behind the near plane or beyond the far plane
  int64_t pixels_covered = 0;
};

/// Renders `meshes` into one image with a shared z-buffer. A mesh without normals is shaded
/// flat. Errors: invalid settings, non-finite positions, face indices out of range.
StatusOr<Image> render_meshes(const std::vector<const TriangleMesh*>& meshes, const Camera& camera,
                              const RenderSettings& settings, RenderReport* report = nullptr);
StatusOr<Image> render_mesh(const TriangleMesh& mesh, const Camera& camera,
                            const RenderSettings& settings, RenderReport* report = nullptr);

/// glTF's normalTexture on one mesh, shaded as glTF's reference viewer and MikkTSpace's pixel
/// shader do: at each pixel the interpolated vertex normal N and tangent T, the bitangent
/// B = w cross(N, T), the texel's (x, y, z) = 2 rgb - 1 (x, y times `scale`), and the shading
/// normal normalize(x T + y B + z N). The map is sampled bilinearly at the mesh's chart UV
/// (uvs + uv_faces, v up; texel convention of map/displacement_image.h: glTF's t = 1 - v).
struct NormalMapping {
  const Image* normal_map = nullptr;
  std::vector<Tangent> tangents;  ///< one per position (glTF TANGENT)
  double scale = 1.0;             ///< glTF normalTexture.scale
};

/// render_mesh with a normal map (Lambert shading only; the other shadings ignore it). Errors:
/// as render_mesh; a mapping without a map, without one tangent per vertex, or a mesh without
/// a chart or normals.
StatusOr<Image> render_mesh(const TriangleMesh& mesh, const NormalMapping& mapping,
                            const Camera& camera, const RenderSettings& settings,
                            RenderReport* report = nullptr);

/// World point -> (pixel x, pixel y, view depth in m). Pixel coordinates are continuous: the
/// centre of pixel (i, j) is (i + 0.5, j + 0.5).
Vec3 project_to_pixel(const Camera& camera, int width, int height, Vec3 world);

/// A colour ramp for heat maps (blue -> cyan -> green -> yellow -> red, as Metro's), value
/// clamped to [lo, hi]; NaN gives grey.
Rgba8 heat_color(double value, double lo, double hi);
std::vector<Rgba8> heat_colors(const std::vector<double>& values, double lo, double hi);

/// A scalar image (a displacement map, Fig. 10) as grey: lo -> black, hi -> white; NaN
/// (no data) -> `missing`. `values` is row-major, width * height, row 0 at the top.
StatusOr<Image> grey_image(const std::vector<double>& values, int width, int height, double lo,
                           double hi, Rgba8 missing = {255, 0, 255, 255});

/// Images side by side (top-aligned), padded with `fill`; for "each level" strips.
Image concat_horizontal(const std::vector<Image>& images, Rgba8 fill = {255, 255, 255, 255});

/// 8-bit RGBA PNG (through the imageio plug-in: imageio/image_file.h).
Status write_png(const Image& image, const std::string& path);
StatusOr<Image> read_png(const std::string& path);

}  // namespace scanrig
