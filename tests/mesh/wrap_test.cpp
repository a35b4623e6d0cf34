// The scan's wrap (mesh/wrap.h): closed, genus 0 where the solid is, on the surface where the
// solid is convex, bridging gaps narrower than twice the closing radius and nothing wider.
#include "mesh/wrap.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "mesh/primitives.h"
#include "mesh/topology.h"

namespace scanrig {
namespace {

TriangleMesh translated(TriangleMesh m, Vec3 d) {
  for (Vec3& p : m.positions) p += d;
  return m;
}

TriangleMesh joined(const TriangleMesh& a, const TriangleMesh& b) {
  TriangleMesh m = a;
  const auto offset = static_cast<int32_t>(a.positions.size());
  m.positions.insert(m.positions.end(), b.positions.begin(), b.positions.end());
  for (Face f : b.faces) m.faces.push_back({f[0] + offset, f[1] + offset, f[2] + offset});
  m.normals.clear();
  return m;
}

TEST(Wrap, ASphereIsWrappedOnItsSurface) {
  const TriangleMesh sphere = icosphere(5, 0.3);
  WrapReport report;
  const auto wrap = wrap_scan(sphere, {.lift_m = 0, .target_vertices = 800}, &report);
  ASSERT_TRUE(wrap.ok()) << wrap.status();
  const TopologyReport topo = analyze_topology(*wrap);
  EXPECT_TRUE(topo.closed_manifold());
  EXPECT_EQ(topo.genus, 0);
  EXPECT_EQ(report.genus, 0);
  EXPECT_NEAR(static_cast<double>(wrap->vertex_count()), 800, 240);
  double worst = 0, mean = 0;
  for (const Vec3& p : wrap->positions) {
    worst = std::max(worst, std::abs(norm(p) - 0.3));
    mean += (norm(p) - 0.3) / static_cast<double>(wrap->positions.size());
  }
  EXPECT_LT(std::abs(mean), 0.25 * report.voxel_m) << "no bias in or out";
  // Within 1.5 grid spacings of the sphere (the outside's border is quantised to a spacing).
  EXPECT_LT(worst, 1.5 * report.voxel_m) << "mean " << mean;
  for (size_t v = 0; v < wrap->positions.size(); ++v) {
    EXPECT_GT(dot(wrap->normals[v], normalized(wrap->positions[v])), 0.5) << "faces outwards";
  }
}

TEST(Wrap, TheLiftMovesTheWrapOutwards) {
  const TriangleMesh sphere = icosphere(5, 0.3);
  WrapReport report;
  const auto wrap = wrap_scan(sphere, {.lift_m = 0.012, .target_vertices = 800}, &report);
  ASSERT_TRUE(wrap.ok()) << wrap.status();
  double mean = 0;
  for (const Vec3& p : wrap->positions) {
    mean += (norm(p) - 0.3) / static_cast<double>(wrap->positions.size());
  }
  EXPECT_NEAR(mean, 0.012, 0.25 * report.voxel_m);
}

TEST(Wrap, AHoleInTheScanDoesNotLetTheOutsideIn) {
  TriangleMesh sphere = icosphere(5, 0.3);
  std::vector<Face> kept;
  for (const Face& f : sphere.faces) {
    // A cap of radius 2.4 cm removed: narrower than the closing ball (r = 3 cm).
    if (sphere.positions[f[0]].y < 0.299) kept.push_back(f);
  }
  ASSERT_LT(kept.size(), sphere.faces.size());
  sphere.faces = kept;
  const auto wrap = wrap_scan(sphere, {.target_vertices = 800});
  ASSERT_TRUE(wrap.ok()) << wrap.status();
  EXPECT_TRUE(analyze_topology(*wrap).closed_manifold());
  for (const Vec3& p : wrap->positions) EXPECT_GT(norm(p), 0.28) << "the wrap fell inside";
}

TEST(Wrap, ANarrowGapIsBridgedAndAWideOneIsNot) {
  const TriangleMesh ball = icosphere(4, 0.15);
  const auto bridged_at = [&](double gap_m) {
    const double x = 0.15 + gap_m / 2;
    const TriangleMesh pair = joined(translated(ball, {-x, 0, 0}), translated(ball, {x, 0, 0}));
    const auto wrap = wrap_scan(pair, {.closing_radius_m = 0.03, .target_vertices = 800});
    EXPECT_TRUE(wrap.ok()) << wrap.status();
    if (!wrap.ok()) return false;
    EXPECT_EQ(analyze_topology(*wrap).genus, 0);
    bool left = false, right = false;
    for (const Vec3& p : wrap->positions) (p.x < 0 ? left : right) = true;
    return left && right;
  };
  EXPECT_TRUE(bridged_at(0.03)) << "a 3 cm gap is narrower than 2 r = 6 cm";
  EXPECT_FALSE(bridged_at(0.12)) << "a 12 cm gap is not (the largest component is one ball)";
}

TEST(Wrap, BadSettingsAreNamed) {
  const TriangleMesh sphere = icosphere(2, 0.3);
  const auto small_radius = wrap_scan(sphere, {.voxel_m = 0.01, .closing_radius_m = 0.015});
  ASSERT_FALSE(small_radius.ok());
  EXPECT_NE(std::string(small_radius.status().message()).find("closing_radius_m"),
            std::string::npos);
  EXPECT_FALSE(wrap_scan(TriangleMesh{}, {}).ok());
}

}  // namespace
}  // namespace scanrig
