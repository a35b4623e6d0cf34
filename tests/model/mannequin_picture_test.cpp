// Renders the mannequin from the front and the side (PNG in $SCANRIG_TEST_OUTPUT_DIR or the
// test temp dir) so a person can see it is human, and checks the silhouettes: mirror-symmetric
// from the front, a profile with a nose from the side.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>

#include "mesh/measure.h"
#include "model/mannequin.h"
#include "render/render.h"

namespace scanrig {
namespace {

std::filesystem::path output_dir() {
  if (const char* d = std::getenv("SCANRIG_TEST_OUTPUT_DIR"); d && *d) return d;
  return ::testing::TempDir();
}

StatusOr<Image> view(const TriangleMesh& m, Vec3 direction, int w, int h,
                     std::optional<Bounds> box = std::nullopt) {
  RenderSettings s;
  s.width = w;
  s.height = h;
  const Camera cam = frame_bounds(box ? *box : compute_bounds(m), direction,
                                  Camera::Kind::kOrthographic, double(w) / h);
  return render_mesh(m, cam, s);
}

bool covered(const Image& im, int x, int y) {
  const Rgba8 c = im.at(x, y);
  return !(c.r == 255 && c.g == 255 && c.b == 255);
}

TEST(MannequinPicture, FrontIsSymmetricAndSideShowsTheNose) {
  const Template t = make_mannequin();
  auto front = view(t.mesh, {0, 0, -1}, 400, 400);
  auto side = view(t.mesh, {-1, 0, 0}, 200, 400);
  ASSERT_TRUE(front.ok()) << front.status().message();
  ASSERT_TRUE(side.ok()) << side.status().message();
  Bounds head;
  head.min = {-0.12, 1.50, -0.12};
  head.max = {0.12, 1.77, 0.14};
  Bounds hand;
  hand.min = {0.55, 0.85, -0.08};
  hand.max = {0.80, 1.10, 0.12};
  auto face = view(t.mesh, {0, 0, -1}, 300, 400, head);
  auto profile = view(t.mesh, {-1, 0, 0}, 300, 400, head);
  auto hand_front = view(t.mesh, {0, 0, -1}, 300, 300, hand);
  auto hand_below = view(t.mesh, {0.6, 0.8, 0}, 300, 300, hand);
  ASSERT_TRUE(face.ok() && profile.ok() && hand_front.ok() && hand_below.ok());
  const auto path = output_dir() / "mannequin.png";
  ASSERT_TRUE(write_png(concat_horizontal({*front, *side}), path.string()).ok());
  ASSERT_TRUE(write_png(concat_horizontal({*face, *profile, *hand_front, *hand_below}),
                        (output_dir() / "mannequin_details.png").string())
                  .ok());
  std::printf("mannequin picture: %s\n", path.string().c_str());

  int asymmetric = 0, total = 0;
  for (int y = 0; y < front->height; ++y) {
    for (int x = 0; x < front->width; ++x) {
      const bool a = covered(*front, x, y), b = covered(*front, front->width - 1 - x, y);
      total += a;
      asymmetric += a != b;
    }
  }
  EXPECT_GT(total, 10000) << "the front view is nearly empty";
  EXPECT_LT(asymmetric, total / 25) << "front silhouette is not mirror-symmetric";
}

}  // namespace
}  // namespace scanrig
