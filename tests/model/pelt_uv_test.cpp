#include "mesh/pelt_uv.h"
#include <cstdio>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <set>

namespace scanrig {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A capsule-like closed surface around the y axis: a latitude/longitude grid on a sphere of
// radius r whose equator is stretched into a cylinder of length `length`. Vertex 0 is the south
// pole, the last vertex the north pole.
TriangleMesh test_capsule(double r = 0.1, double length = 0.4, int segments = 24, int rings = 20) {
  TriangleMesh mesh;
  mesh.positions.push_back({0, -0.5 * length - r, 0});
  for (int i = 1; i < rings; ++i) {
    const double phi = -0.5 * kPi + kPi * i / rings;
    const double y = r * std::sin(phi) + (phi < 0 ? -0.5 : 0.5) * length;
    for (int j = 0; j < segments; ++j) {
      const double theta = 2 * kPi * j / segments;
      mesh.positions.push_back(
          {r * std::cos(phi) * std::cos(theta), y, -r * std::cos(phi) * std::sin(theta)});
    }
  }
  const int north = static_cast<int>(mesh.positions.size());
  mesh.positions.push_back({0, 0.5 * length + r, 0});
  auto ring = [&](int i, int j) { return 1 + (i - 1) * segments + (j % segments); };
  for (int j = 0; j < segments; ++j) mesh.faces.push_back({0, ring(1, j + 1), ring(1, j)});
  for (int i = 1; i + 1 < rings; ++i) {
    for (int j = 0; j < segments; ++j) {
      mesh.faces.push_back({ring(i, j), ring(i, j + 1), ring(i + 1, j + 1)});
      mesh.faces.push_back({ring(i, j), ring(i + 1, j + 1), ring(i + 1, j)});
    }
  }
  for (int j = 0; j < segments; ++j)
    mesh.faces.push_back({ring(rings - 1, j), ring(rings - 1, j + 1), north});
  return mesh;
}

TEST(PeltUvTest, DefaultSettingsAreValid) {
  EXPECT_TRUE(PeltSettings{}.validate().ok()) << "default pelt settings rejected";
  EXPECT_TRUE(SeamTreeSettings{}.validate().ok()) << "default seam settings rejected";
  EXPECT_FALSE(PeltSettings{.margin = 0.5}.validate().ok()) << "a margin of 0.5 leaves no chart";
  EXPECT_FALSE(PeltSettings{.refine_iterations = -1}.validate().ok())
      << "negative refinement iterations accepted";
  EXPECT_FALSE(PeltSettings{.boundary_barrier_fraction = -1}.validate().ok())
      << "negative barrier range accepted";
}

TEST(PeltUvTest, SymmetricDirichletRefinementLowersStretchAndStaysInjective) {
  TriangleMesh mesh = test_capsule();
  const int32_t north = mesh.vertex_count() - 1;
  auto seams = seam_tree(mesh, {0, north}, {}, {});
  ASSERT_TRUE(seams.ok()) << seams.status();
  TriangleMesh plain_mesh = mesh;
  auto plain = pelt_uv(&plain_mesh, *seams, PeltSettings{.refine_iterations = 0});
  ASSERT_TRUE(plain.ok()) << plain.status();
  EXPECT_EQ(plain->refine_termination, "not run") << "refinement ran although disabled";
  auto refined = pelt_uv(&mesh, *seams);
  ASSERT_TRUE(refined.ok()) << refined.status();
  EXPECT_GT(refined->refine_iterations, 0) << "refinement did not run: " << refined->notes;
  EXPECT_NE(refined->method.find("+sd"), std::string::npos) << "winner not refined";
  EXPECT_EQ(refined->stats.flipped_triangles, 0) << "refinement flipped a triangle";
  EXPECT_EQ(refined->stats.boundary_crossings, 0) << "refinement made the boundary cross";
  // Only the mean is compared: symmetric Dirichlet trades a little peak stretch on this
  // smooth capsule for a lower average (on the bodies it removes the peaks, template tests).
  EXPECT_LE(refined->stats.mean_stretch, plain->stats.mean_stretch + 1e-9)
      << "refinement raised the mean stretch";
  std::printf("capsule stretch: ARAP mean %.3f max %.3f; refined mean %.3f max %.3f\n",
              plain->stats.mean_stretch, plain->stats.max_stretch, refined->stats.mean_stretch,
              refined->stats.max_stretch);
}

TEST(PeltUvTest, CapsuleCutAlongMeridianIsAFlipFreeSingleChart) {
  TriangleMesh mesh = test_capsule();
  const int32_t north = mesh.vertex_count() - 1;
  auto seams = seam_tree(mesh, {0, north}, {}, {});
  ASSERT_TRUE(seams.ok()) << seams.status();
  auto cut = cut_along_seams(mesh, *seams);
  ASSERT_TRUE(cut.ok()) << cut.status();
  EXPECT_EQ(cut->euler_characteristic, 1) << "cut capsule is not a disk";
  // A meridian seam with k edges duplicates its k-1 inner vertices.
  EXPECT_EQ(static_cast<int>(cut->uv_vertex_to_vertex.size()),
            mesh.vertex_count() + static_cast<int>(seams->size()) - 1)
      << "seam-aware indexing should duplicate exactly the inner seam vertices";

  auto report = pelt_uv(&mesh, *seams);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->stats.chart_count, 1) << "expected one chart";
  EXPECT_EQ(report->stats.flipped_triangles, 0) << "flipped triangles in the chart";
  EXPECT_EQ(report->stats.boundary_crossings, 0) << "the chart overlaps itself";
  // A capsule is nearly developable apart from its caps: ARAP should get close to isometric.
  EXPECT_LT(report->stats.mean_stretch, 1.25) << "mean stretch too high, method " << report->method;
  EXPECT_GE(report->stats.mean_stretch, 1.0) << "stretch below the isometric bound";
  for (const Vec2& uv : mesh.uvs) {
    EXPECT_GE(uv.x, 0.01 - 1e-12) << "uv outside the margin";
    EXPECT_LE(uv.x, 0.99 + 1e-12) << "uv outside the margin";
    EXPECT_GE(uv.y, 0.01 - 1e-12) << "uv outside the margin";
    EXPECT_LE(uv.y, 0.99 + 1e-12) << "uv outside the margin";
  }
  const UvChartStats again = uv_chart_stats(mesh);
  EXPECT_NEAR(again.mean_stretch, report->stats.mean_stretch, 1e-12)
      << "uv_chart_stats disagrees with the report";
  EXPECT_EQ(again.chart_count, 1) << "uv_chart_stats chart count";
}

TEST(PeltUvTest, BranchesJoinIntoOneTree) {
  TriangleMesh mesh = test_capsule(0.1, 0.4, 32, 24);
  const int32_t north = mesh.vertex_count() - 1;
  // Three points on the equator belt as branches.
  const std::vector<int32_t> branches{1 + 11 * 32 + 0, 1 + 11 * 32 + 10, 1 + 5 * 32 + 20};
  auto seams = seam_tree(mesh, {0, north}, branches, {});
  ASSERT_TRUE(seams.ok()) << seams.status();
  std::set<int32_t> vertices;
  for (const Edge& e : *seams) vertices.insert(e.begin(), e.end());
  EXPECT_EQ(vertices.size(), seams->size() + 1) << "the seam set is not a tree";
  for (int32_t b : branches) EXPECT_TRUE(vertices.count(b)) << "branch " << b << " not reached";
  auto report = pelt_uv(&mesh, *seams);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->stats.flipped_triangles, 0) << "flips after a branched cut";
  EXPECT_EQ(report->stats.boundary_crossings, 0) << "overlap after a branched cut";
  EXPECT_EQ(report->stats.chart_count, 1) << "expected one chart";
}

TEST(PeltUvTest, PenaltySteersTheSeamToThePreferredSide) {
  TriangleMesh mesh = test_capsule();
  const int32_t north = mesh.vertex_count() - 1;
  std::vector<double> penalty(mesh.positions.size());
  for (size_t i = 0; i < penalty.size(); ++i) {
    const Vec3 p = mesh.positions[i];
    const double rho = std::hypot(p.x, p.z);
    // Prefer the -z side.
    penalty[i] = rho > 1e-9 ? 0.5 * (1 + p.z / rho) : 0.5;
  }
  auto seams = seam_tree(mesh, {0, north}, {}, penalty);
  ASSERT_TRUE(seams.ok()) << seams.status();
  for (const Edge& e : *seams) {
    for (int32_t v : e) {
      if (v == 0 || v == north) continue;
      EXPECT_LT(mesh.positions[v].z, 0) << "seam vertex " << v << " is on the penalised side";
    }
  }
}

TEST(PeltUvTest, BadSeamsAreRejectedWithAReason) {
  const TriangleMesh mesh = test_capsule();
  EXPECT_FALSE(cut_along_seams(mesh, {}).ok()) << "no seam cannot open a closed surface";
  EXPECT_FALSE(cut_along_seams(mesh, {{0, 100}}).ok()) << "a non-edge seam was accepted";
  // A closed loop of seams (one latitude ring) cuts the capsule in two: not a disk.
  std::vector<Edge> ring;
  for (int j = 0; j < 24; ++j) ring.push_back({1 + 5 * 24 + j, 1 + 5 * 24 + (j + 1) % 24});
  const auto loop = cut_along_seams(mesh, ring);
  ASSERT_FALSE(loop.ok()) << "a seam cycle was accepted";
  EXPECT_NE(std::string(loop.status().message()).find("boundary loop"), std::string::npos)
      << loop.status();
  // An open mesh is refused.
  TriangleMesh open = mesh;
  open.faces.pop_back();
  EXPECT_FALSE(cut_along_seams(open, {{0, 1}}).ok()) << "an open mesh was accepted";
  EXPECT_FALSE(seam_tree(mesh, {0, 0}, {}, {}).ok()) << "a trunk of one vertex was accepted";
  EXPECT_FALSE(seam_tree(mesh, {0, 5}, {}, {0.5}).ok()) << "wrong penalty count was accepted";
}

}  // namespace
}  // namespace scanrig
