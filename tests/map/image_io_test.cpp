// Displacement images on disk (16-bit PNG, float EXR) and editing (paper section 6.3, Fig. 14):
// a bump painted into the image shows up in the reconstructed mesh. One binary for everything
// that links OpenImageIO, which is slow to start (~260 libraries).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "map/image_io.h"
#include "map/map_scan.h"
#include "map/procedural.h"
#include "reconstruct/reconstruct.h"

namespace scanrig {
namespace {

std::filesystem::path temp_dir() {
  auto dir =
      std::filesystem::temp_directory_path() / ("scanrig_image_io_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir;
}

TEST(ImageIo, PngAndExrRoundTripWithMetadataAndEditing) {
  const auto dir = temp_dir();
  // A real map of a detailed sphere scan.
  const TriangleMesh control = testing::make_uv_sphere(0.4, 24, 12);
  const TriangleMesh scan = testing::make_detailed_sphere_scan(0.4, 128, 64);
  auto mapped = map_scan(control, scan, MapSettings{.resolution = 512});
  ASSERT_TRUE(mapped.ok()) << mapped.status();
  const DisplacementImage& image = mapped->image;

  const std::string png = (dir / "map.png").string(), exr = (dir / "map.exr").string();
  ASSERT_TRUE(write_displacement_image(png, image).ok());
  ASSERT_TRUE(write_displacement_image(exr, image).ok());
  auto from_png = read_displacement_image(png);
  auto from_exr = read_displacement_image(exr);
  ASSERT_TRUE(from_png.ok()) << from_png.status();
  ASSERT_TRUE(from_exr.ok()) << from_exr.status();
  ASSERT_EQ(from_png->width, image.width);
  ASSERT_EQ(from_png->height, image.height);
  EXPECT_NEAR(from_png->offset_m, image.offset_m, 1e-12) << "offset metadata";
  EXPECT_NEAR(from_png->scale_m, image.scale_m, 1e-15) << "scale metadata";
  EXPECT_NEAR(from_exr->quantisation_error_m, image.quantisation_error_m, 1e-15) << "e metadata";
  double png_err = 0, exr_err = 0;
  for (size_t i = 0; i < image.d_m.size(); ++i) {
    png_err = std::max(png_err, std::abs(double(from_png->d_m[i]) - image.d_m[i]));
    exr_err = std::max(exr_err, std::abs(double(from_exr->d_m[i]) - image.d_m[i]));
  }
  EXPECT_LE(png_err, image.quantisation_error_m * 1.01 + 1e-9) << "PNG error above e";
  EXPECT_EQ(exr_err, 0) << "EXR stores floats exactly";

  // Editing: paint a 3 mm Gaussian bump into the image at a chart point, save, read back,
  // reconstruct, and find the bump on the surface there (and nowhere far from it).
  const int32_t face = 150;
  const Vec2 centre_uv = chart_point(control, face, 1.0 / 3, 1.0 / 3);
  DisplacementImage edited = *from_png;
  const Vec2 c = uv_to_texel(edited, centre_uv);
  const double sigma = 6;  // texels
  for (int y = 0; y < edited.height; ++y) {
    for (int x = 0; x < edited.width; ++x) {
      const double r2 = (x - c.x) * (x - c.x) + (y - c.y) * (y - c.y);
      edited.at(x, y) += static_cast<float>(0.003 * std::exp(-r2 / (2 * sigma * sigma)));
    }
  }
  const std::string edited_png = (dir / "edited.png").string();
  ASSERT_TRUE(write_displacement_image(edited_png, edited).ok());
  auto reread = read_displacement_image(edited_png);
  ASSERT_TRUE(reread.ok()) << reread.status();
  auto before = reconstruct_level(control, *from_png, 3);
  auto after = reconstruct_level(control, *reread, 3);
  ASSERT_TRUE(before.ok() && after.ok());
  double at_bump = 0, far_away = 0;
  for (int32_t v = 0; v < after->mesh.vertex_count(); ++v) {
    const auto& b = after->binding[v];
    const Vec2 uv = chart_point(control, b.face, b.a, b.b);
    const Vec2 t = uv_to_texel(edited, uv);
    const double r = std::hypot(t.x - c.x, t.y - c.y);
    const double moved = distance(after->mesh.positions[v], before->mesh.positions[v]);
    if (r < sigma / 2) at_bump = std::max(at_bump, moved);
    if (r > 6 * sigma) far_away = std::max(far_away, moved);
  }
  // Within half a sigma of the centre the bump is at least exp(-1/8) of its 3 mm height.
  EXPECT_GT(at_bump, 0.0026) << "the painted 3 mm bump is in the mesh";
  EXPECT_LT(at_bump, 0.0031) << "and no higher than painted";
  EXPECT_LT(far_away, 2 * image.quantisation_error_m + 1e-7) << "nothing moved far from it";
  std::filesystem::remove_all(dir);
}

// Writes `size` bytes to TempDir()/name and reads them as a displacement image.
StatusOr<DisplacementImage> read_written_bytes(const std::string& name, const unsigned char* bytes,
                                               size_t size) {
  const std::string path = (temp_dir() / name).string();
  std::FILE* f = std::fopen(path.c_str(), "wb");
  EXPECT_NE(f, nullptr);
  if (f == nullptr) return absl::InternalError("cannot write " + path);
  std::fwrite(bytes, 1, size, f);
  std::fclose(f);
  return read_displacement_image(path);
}

// Found by fuzz_displacement: 53 bytes of OpenEXR header whose attribute states more bytes than
// the file has; OpenEXR allocated it (2 GB) before failing. Refused before OpenEXR reads it.
TEST(ImageIo, ExrHeaderStatingMoreThanTheFileIsRefusedBeforeReading) {
  const unsigned char bytes[] = {0x76, 0x2f, 0x31, 0x01, 0x02, 0x00, 0x00, 0x00, 0x63, 0x61, 0x01,
                                 0x70, 0x44, 0x61, 0x74, 0x65, 0x00, 0x73, 0x74, 0x72, 0x69, 0x6e,
                                 0x67, 0x00, 0x13, 0x00, 0x00, 0x76, 0x2f, 0x31, 0x01, 0x02, 0x00,
                                 0x00, 0x00, 0x63, 0x61, 0x70, 0x44, 0x61, 0x74, 0x65, 0x00, 0x73,
                                 0x74, 0x72, 0x69, 0x6e, 0x67, 0x00, 0x13, 0x00, 0x00};
  const auto r = read_written_bytes("hostile.exr", bytes, sizeof bytes);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(r.status().message()).find("malformed OpenEXR header"), std::string::npos)
      << r.status();
}

// fuzz_displacement: a PNG whose tEXt chunk states 1,979,711,630 bytes (the file has a few
// hundred) made libpng allocate 2 GB; the chunks are walked first.
TEST(ImageIo, PngChunkStatingMoreThanTheFileIsRefusedBeforeReading) {
  const unsigned char bytes[] = {
      0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0x00, 0x00, 0x0d, 0x49,
      0x48, 0x44, 0x52, 0x00, 0x00, 0x00, 0x08, 0x00, 0x00, 0x00, 0x08, 0x10, 0x00,
      0x00, 0x00, 0x00, 0xb1, 0xf4, 0x3d, 0x14, 0x00, 0x00, 0x00, 0x09, 0x6f, 0x46,
      0x46, 0x73, 0x08, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xda, 0x2a,
      0xb6, 0xce, 0x76, 0x00, 0x00, 0x8e, 0x74, 0x45, 0x58, 0x74, 0x44, 0x65, 0x73,
      0x63, 0x72, 0x69, 0x70, 0x74, 0x69, 0x6f, 0x00, 0x00, 0x00, 0xe7, 0x61, 0x6e,
  };
  const auto r = read_written_bytes("hostile.png", bytes, sizeof bytes);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(r.status().message()).find("malformed PNG: chunk 'tEXt'"),
            std::string::npos)
      << r.status();
}

TEST(ImageIo, RejectsBadFiles) {
  const auto dir = temp_dir();
  EXPECT_EQ(read_displacement_image((dir / "missing.png").string()).status().code(),
            absl::StatusCode::kNotFound)
      << "a missing file";
  EXPECT_EQ(read_displacement_image((dir / "map.jpg").string()).status().code(),
            absl::StatusCode::kInvalidArgument)
      << "an unsupported extension";
  const std::string junk = (dir / "junk.png").string();
  {
    std::FILE* f = std::fopen(junk.c_str(), "wb");
    std::fputs("not a png", f);
    std::fclose(f);
  }
  EXPECT_FALSE(read_displacement_image(junk).ok()) << "a corrupt PNG";
  EXPECT_FALSE(write_displacement_image((dir / "empty.png").string(), DisplacementImage{}).ok())
      << "an empty image";
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace scanrig
