#include "core/vec.h"

#include <gtest/gtest.h>

namespace scanrig {
namespace {

TEST(Vec, CrossIsOrthogonalAndSkewMatchesCross) {
  const Vec3 a{1, 2, 3}, b{-2, 0.5, 4};
  const Vec3 c = cross(a, b);
  EXPECT_NEAR(dot(c, a), 0, 1e-12);
  EXPECT_NEAR(dot(c, b), 0, 1e-12);
  const Vec3 s = skew(a) * b;
  EXPECT_NEAR(norm(s - c), 0, 1e-12) << "skew(a) * b must equal a x b";
}

TEST(Vec, TransformCompositionAppliesRightFirst) {
  Transform shift{Mat3::identity(), {1, 0, 0}};
  Transform flip{Mat3{{{{-1, 0, 0}, {0, 1, 0}, {0, 0, 1}}}}, {}};
  const Vec3 p = (flip * shift).apply({1, 1, 1});
  EXPECT_EQ(p, (Vec3{-2, 1, 1})) << "flip * shift must shift first";
}

}  // namespace
}  // namespace scanrig
