#include "render/render.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

namespace scanrig {
namespace {

constexpr double kPi = 3.14159265358979323846;
const Rgba8 kWhite{255, 255, 255, 255};

TriangleMesh cube(double side, Vec3 center = {}) {
  TriangleMesh m;
  const double h = 0.5 * side;
  for (int i = 0; i < 8; ++i) {
    m.positions.push_back(center + Vec3{(i & 1) ? h : -h, (i & 2) ? h : -h, (i & 4) ? h : -h});
  }
  m.faces = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
             {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  return m;
}

TriangleMesh uv_sphere(double radius, int rings, int segments) {
  TriangleMesh m;
  m.positions.push_back({0, radius, 0});
  m.normals.push_back({0, 1, 0});
  for (int r = 1; r < rings; ++r) {
    const double theta = kPi * r / rings;
    for (int s = 0; s < segments; ++s) {
      const double phi = 2 * kPi * s / segments;
      const Vec3 n{std::sin(theta) * std::cos(phi), std::cos(theta),
                   std::sin(theta) * std::sin(phi)};
      m.positions.push_back(radius * n);
      m.normals.push_back(n);
    }
  }
  m.positions.push_back({0, -radius, 0});
  m.normals.push_back({0, -1, 0});
  const int south = m.vertex_count() - 1;
  auto id = [&](int r, int s) { return 1 + (r - 1) * segments + (s % segments); };
  for (int s = 0; s < segments; ++s) {
    m.faces.push_back({0, id(1, s + 1), id(1, s)});
    m.faces.push_back({south, id(rings - 1, s), id(rings - 1, s + 1)});
    for (int r = 1; r < rings - 1; ++r) {
      m.faces.push_back({id(r, s), id(r, s + 1), id(r + 1, s)});
      m.faces.push_back({id(r, s + 1), id(r + 1, s + 1), id(r + 1, s)});
    }
  }
  return m;
}

bool covered(const Image& im, int x, int y, Rgba8 background = kWhite) {
  return !(im.at(x, y) == background);
}

// Moller-Trumbore: does the ray hit the triangle (in front of the origin)?
bool ray_hits(Vec3 o, Vec3 d, Vec3 a, Vec3 b, Vec3 c) {
  const Vec3 e1 = b - a, e2 = c - a, p = cross(d, e2);
  const double det = dot(e1, p);
  if (std::abs(det) < 1e-15) return false;
  const Vec3 t = o - a;
  const double u = dot(t, p) / det;
  if (u < 0 || u > 1) return false;
  const Vec3 q = cross(t, e1);
  const double v = dot(d, q) / det;
  if (v < 0 || u + v > 1) return false;
  return dot(e2, q) / det > 0;
}

TEST(Render, OrthographicCubeCoversExactlyItsProjectedSquare) {
  Camera cam;
  cam.kind = Camera::Kind::kOrthographic;
  cam.eye = {0, 0, 5};
  cam.target = {0, 0, 0};
  cam.ortho_height_m = 2.0;
  RenderSettings s;
  s.width = s.height = 64;
  RenderReport report;
  auto image = render_mesh(cube(1.0), cam, s, &report);
  ASSERT_TRUE(image.ok()) << image.status();
  // The image spans [-1, 1]^2 in 64 pixels; the cube's front face [-0.5, 0.5]^2 is pixels
  // 16..47 in both directions, and nothing else.
  int wrong = 0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      const bool inside = x >= 16 && x < 48 && y >= 16 && y < 48;
      wrong += covered(*image, x, y) != inside;
    }
  EXPECT_EQ(wrong, 0) << "pixels disagreeing with the projected square";
  EXPECT_EQ(report.pixels_covered, 32 * 32) << "covered pixel count";
  const Vec3 p = project_to_pixel(cam, 64, 64, {0.5, 0.5, 0.5});
  EXPECT_NEAR(p.x, 48, 1e-9) << "projected corner x";
  EXPECT_NEAR(p.y, 16, 1e-9) << "projected corner y (row 0 at the top)";
  EXPECT_NEAR(p.z, 4.5, 1e-9) << "view depth";
}

TEST(Render, PerspectiveSphereSilhouetteMatchesRayCastMesh) {
  const TriangleMesh sphere = uv_sphere(0.5, 16, 32);
  Camera cam;
  cam.kind = Camera::Kind::kPerspective;
  cam.eye = {0.3, 0.4, 3};
  cam.target = {0, 0, 0};
  cam.vertical_fov_rad = 0.6;
  RenderSettings s;
  s.width = 96;
  s.height = 80;
  auto image = render_mesh(sphere, cam, s);
  ASSERT_TRUE(image.ok()) << image.status();
  // Independent check: a ray through each pixel centre against every triangle.
  const Vec3 f = normalized(cam.target - cam.eye), r = normalized(cross(f, cam.up)),
             u = cross(r, f);
  const double t = std::tan(0.5 * cam.vertical_fov_rad), aspect = 96.0 / 80.0;
  int mismatches = 0, inside = 0;
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x) {
      const double nx = (x + 0.5) / s.width * 2 - 1, ny = 1 - (y + 0.5) / s.height * 2;
      const Vec3 d = f + nx * t * aspect * r + ny * t * u;
      bool hit = false;
      for (const Face& face : sphere.faces) {
        if (ray_hits(cam.eye, d, sphere.positions[face[0]], sphere.positions[face[1]],
                     sphere.positions[face[2]])) {
          hit = true;
          break;
        }
      }
      inside += hit;
      mismatches += hit != covered(*image, x, y);
    }
  EXPECT_EQ(mismatches, 0) << "silhouette pixels disagreeing with the ray-cast mesh";
  // And against the analytic disc of the true sphere: the polygon is inscribed, so slightly
  // smaller; the projected radius is f * r / sqrt(D^2 - r^2) in tangent units.
  const double D = norm(cam.eye);
  const double radius_px = 0.5 * s.height / t * 0.5 / std::sqrt(D * D - 0.25);
  const double disc = kPi * radius_px * radius_px;
  EXPECT_LT(inside, disc * 1.01) << "covered area vs the true sphere's disc";
  EXPECT_GT(inside, disc * 0.95) << "covered area vs the true sphere's disc";
}

TEST(Render, NearerSurfaceWinsWhateverTheDrawOrder) {
  TriangleMesh near_quad = cube(1.0, {0, 0, 0.5}), far_quad = cube(1.0, {0.3, 0, -1});
  near_quad.colors.assign(8, Rgba8{255, 0, 0, 255});
  far_quad.colors.assign(8, Rgba8{0, 0, 255, 255});
  Camera cam;
  cam.eye = {0, 0, 5};
  cam.target = {0, 0, 0};
  RenderSettings s;
  s.width = s.height = 48;
  s.shading = RenderSettings::Shading::kUnlit;
  for (int order = 0; order < 2; ++order) {
    std::vector<const TriangleMesh*> meshes = {&near_quad, &far_quad};
    if (order) std::swap(meshes[0], meshes[1]);
    auto image = render_meshes(meshes, cam, s);
    ASSERT_TRUE(image.ok()) << image.status();
    EXPECT_EQ(image->at(24, 24), (Rgba8{255, 0, 0, 255})) << "order " << order << ": centre";
    const Vec3 p = project_to_pixel(cam, 48, 48, {0.75, 0, -0.5});  // only the far cube
    EXPECT_EQ(image->at(int(p.x), int(p.y)), (Rgba8{0, 0, 255, 255}))
        << "order " << order << ": far cube visible beside the near one";
  }
}

TEST(Render, SharedEdgesLeaveNoHolesAndNoDoubleCover) {
  // A fan of thin triangles around a centre that sits exactly on a pixel centre: every pixel
  // centre of the covered disc is owned by exactly one triangle, none left out.
  TriangleMesh fan;
  fan.positions.push_back({0, 0, 0});
  const int n = 37;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * kPi * i / n;
    fan.positions.push_back({0.9 * std::cos(a), 0.9 * std::sin(a), 0});
  }
  for (int i = 0; i < n; ++i) fan.faces.push_back({0, 1 + i, 1 + (i + 1) % n});
  fan.colors.assign(fan.positions.size(), Rgba8{10, 10, 10, 255});
  Camera cam;
  cam.kind = Camera::Kind::kOrthographic;
  cam.eye = {0, 0, 2};
  cam.target = {0, 0, 0};
  cam.ortho_height_m = 2.0 * 33.0 / 32.0;  // pixel centre 32 lands on the fan's centre
  RenderSettings s;
  s.width = s.height = 65;
  s.shading = RenderSettings::Shading::kUnlit;
  RenderReport report;
  auto image = render_mesh(fan, cam, s, &report);
  ASSERT_TRUE(image.ok()) << image.status();
  int64_t count = 0;
  for (const Rgba8& p : image->pixels) count += !(p == kWhite);
  EXPECT_EQ(count, report.pixels_covered) << "every covered pixel counted once";
  EXPECT_TRUE(covered(*image, 32, 32)) << "the fan's centre pixel is covered";
  for (int y = 20; y < 45; ++y)
    for (int x = 20; x < 45; ++x) EXPECT_TRUE(covered(*image, x, y)) << "hole at " << x << "," << y;
}

TEST(Render, LambertFollowsTheLightAndUnlitKeepsColours) {
  const TriangleMesh sphere = uv_sphere(0.5, 24, 48);
  Camera cam;
  cam.eye = {0, 0, 3};
  cam.target = {0, 0, 0};
  RenderSettings s;
  s.width = s.height = 64;
  s.light_direction = {0, 0, -1};  // head-on from the viewer
  s.ambient = 0.0;
  s.two_sided = false;
  auto image = render_mesh(sphere, cam, s);
  ASSERT_TRUE(image.ok()) << image.status();
  const Rgba8 centre = image->at(32, 32);
  int edge_x = 0;
  for (int x = 0; x < 32; ++x) {
    if (covered(*image, x, 32)) {
      edge_x = x;
      break;
    }
  }
  EXPECT_GT(centre.r, 190) << "the surface facing the light is bright";
  EXPECT_LT(image->at(edge_x, 32).r, centre.r / 2) << "the grazing silhouette is dark";

  TriangleMesh colored = sphere;
  colored.colors.assign(colored.positions.size(), Rgba8{12, 200, 77, 255});
  s.shading = RenderSettings::Shading::kUnlit;
  image = render_mesh(colored, cam, s);
  ASSERT_TRUE(image.ok()) << image.status();
  EXPECT_EQ(image->at(32, 32), (Rgba8{12, 200, 77, 255})) << "unlit colours are exact";
}

TEST(Render, RejectsBadInput) {
  TriangleMesh m = cube(1.0);
  Camera cam;
  RenderSettings s;
  s.width = 0;
  EXPECT_FALSE(render_mesh(m, cam, s).ok()) << "zero width";
  s.width = 16;
  m.faces.push_back({0, 1, 99});
  EXPECT_FALSE(render_mesh(m, cam, s).ok()) << "face index out of range";
  m = cube(1.0);
  m.positions[0].x = std::nan("");
  EXPECT_FALSE(render_mesh(m, cam, s).ok()) << "non-finite position";
  cam.target = cam.eye;
  EXPECT_FALSE(render_mesh(cube(1.0), cam, s).ok()) << "degenerate camera";
  EXPECT_TRUE(RenderSettings{}.validate().ok()) << "defaults must be valid";
}

TEST(Render, FrameBoundsKeepsTheWholeBoxInView) {
  Bounds b;
  b.min = {-0.3, 0, -0.2};
  b.max = {0.3, 1.8, 0.2};
  for (Camera::Kind kind : {Camera::Kind::kOrthographic, Camera::Kind::kPerspective}) {
    const Camera cam = frame_bounds(b, {0, 0, -1}, kind, 0.75);
    for (int i = 0; i < 8; ++i) {
      const Vec3 corner{(i & 1) ? b.max.x : b.min.x, (i & 2) ? b.max.y : b.min.y,
                        (i & 4) ? b.max.z : b.min.z};
      const Vec3 p = project_to_pixel(cam, 300, 400, corner);
      EXPECT_TRUE(p.x >= 0 && p.x <= 300 && p.y >= 0 && p.y <= 400 && p.z > cam.near_m)
          << "corner " << i << " out of view";
    }
  }
}

TEST(Render, GreyAndHeatRampsAndPngRoundTrip) {
  auto grey = grey_image({0.0, 0.5, 1.0, std::nan("")}, 2, 2, 0.0, 1.0);
  ASSERT_TRUE(grey.ok()) << grey.status();
  EXPECT_EQ(grey->at(0, 0), (Rgba8{0, 0, 0, 255})) << "lo is black";
  EXPECT_EQ(grey->at(1, 1), (Rgba8{255, 0, 255, 255})) << "missing is magenta";
  EXPECT_EQ(grey->at(0, 1), (Rgba8{255, 255, 255, 255})) << "hi is white";
  EXPECT_FALSE(grey_image({1, 2, 3}, 2, 2, 0, 1).ok()) << "wrong value count";
  EXPECT_EQ(heat_color(0, 0, 1), (Rgba8{0, 0, 255, 255})) << "low is blue";
  EXPECT_EQ(heat_color(1, 0, 1), (Rgba8{255, 0, 0, 255})) << "high is red";
  EXPECT_EQ(heat_color(0.5, 0, 1), (Rgba8{0, 255, 0, 255})) << "middle is green";

  Image im(5, 3);
  for (size_t i = 0; i < im.pixels.size(); ++i) {
    im.pixels[i] = {uint8_t(i * 10), uint8_t(255 - i), uint8_t(i * 3), uint8_t(200 + i)};
  }
  const auto path = std::filesystem::temp_directory_path() / "scanrig_render_test.png";
  ASSERT_TRUE(write_png(im, path.string()).ok());
  auto back = read_png(path.string());
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->width, 5);
  ASSERT_EQ(back->height, 3);
  for (size_t i = 0; i < im.pixels.size(); ++i) {
    EXPECT_EQ(back->pixels[i], im.pixels[i]) << "pixel " << i << " changed in the PNG";
  }
  std::filesystem::remove(path);
  EXPECT_FALSE(write_png(Image{}, path.string()).ok()) << "empty image";
  EXPECT_FALSE(read_png("/nonexistent/x.png").ok()) << "missing file";

  const Image strip = concat_horizontal({Image(2, 3, {1, 2, 3, 255}), Image(4, 1)});
  EXPECT_EQ(strip.width, 6);
  EXPECT_EQ(strip.height, 3);
  EXPECT_EQ(strip.at(3, 2), kWhite) << "padding below the shorter image";
}

}  // namespace
}  // namespace scanrig
