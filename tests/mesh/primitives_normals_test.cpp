#include <gtest/gtest.h>

#include <numbers>

#include "mesh/measure.h"
#include "mesh/normals.h"
#include "mesh/primitives.h"
#include "mesh/topology.h"
#include "mesh/validate.h"

namespace scanrig {
namespace {

// Divergence theorem: positive for a closed mesh oriented outward.
double signed_volume(const TriangleMesh& m) {
  double v = 0;
  for (const Face& t : m.faces) {
    v += dot(m.positions[t[0]], cross(m.positions[t[1]], m.positions[t[2]])) / 6.0;
  }
  return v;
}

TEST(Primitives, AreClosedManifoldOutwardAndOfTheRightGenus) {
  struct Shape {
    const char* name;
    TriangleMesh mesh;
    int64_t genus;
    double volume;
    double tolerance;
  };
  const double pi = std::numbers::pi;
  const Shape shapes[] = {
      {"icosphere", icosphere(4, 2.0), 0, 4.0 / 3.0 * pi * 8, 0.01},
      {"cube", cube(2.0), 0, 8.0, 1e-12},
      {"torus", torus(1.0, 0.25, 64, 32), 1, 2 * pi * pi * 1.0 * 0.0625, 0.01},
      {"capsule", capsule(0.1, 0.3, 48, 12, 4), 0, pi * 0.01 * 0.3 + 4.0 / 3.0 * pi * 0.001, 0.01},
  };
  for (const Shape& s : shapes) {
    ASSERT_TRUE(validate_mesh(s.mesh).ok()) << s.name << ": " << validate_mesh(s.mesh);
    const TopologyReport r = analyze_topology(s.mesh);
    EXPECT_TRUE(r.closed_manifold()) << s.name << " is not closed and manifold";
    EXPECT_TRUE(r.consistently_oriented()) << s.name << " has flipped neighbours";
    EXPECT_EQ(r.component_count, 1) << s.name;
    EXPECT_EQ(r.genus, s.genus) << s.name << " genus";
    EXPECT_EQ(r.euler_characteristic, 2 - 2 * s.genus) << s.name << " Euler characteristic";
    const double v = signed_volume(s.mesh);
    EXPECT_GT(v, 0) << s.name << " is oriented inward";
    EXPECT_NEAR(v / s.volume, 1.0, s.tolerance) << s.name << " volume";
  }
  EXPECT_EQ(icosphere(3).vertex_count(), 10 * 64 + 2) << "icosphere vertex count";
  EXPECT_EQ(icosphere(3).face_count(), 20 * 64) << "icosphere face count";
}

TEST(Normals, SphereVertexNormalsPointRadiallyOutward) {
  TriangleMesh m = icosphere(3, 0.5);
  compute_vertex_normals(m);
  ASSERT_EQ(m.normals.size(), m.positions.size());
  double worst = 1;
  for (int32_t i = 0; i < m.vertex_count(); ++i) {
    worst = std::min(worst, dot(m.normals[i], normalized(m.positions[i])));
    EXPECT_NEAR(norm(m.normals[i]), 1.0, 1e-12) << "normal " << i << " is not unit";
  }
  EXPECT_GT(worst, 0.999) << "a vertex normal deviates from the radial direction";
  for (int32_t f = 0; f < m.face_count(); ++f) {
    const Face& t = m.faces[f];
    const Vec3 centroid = (m.positions[t[0]] + m.positions[t[1]] + m.positions[t[2]]) / 3.0;
    ASSERT_GT(dot(face_normal(m, f), centroid), 0) << "face " << f << " normal points inward";
  }
}

TEST(Normals, AreaWeightingFavoursTheLargerFace) {
  // Two faces at vertex 0: a large one in the z=0 plane and a tiny one in the x=0 plane.
  TriangleMesh m;
  m.positions = {{0, 0, 0}, {10, 0, 0}, {0, 10, 0}, {0, 0, -0.1}, {0, 0.1, 0}};
  m.faces = {{0, 1, 2}, {0, 3, 4}};
  const std::vector<Vec3> n = area_weighted_vertex_normals(m);
  EXPECT_GT(n[0].z, 0.999) << "the large face should dominate vertex 0's normal";
}

TEST(Measure, BoundsAreaAndEdgeLengthOfACube) {
  const TriangleMesh m = cube(2.0);
  const Bounds b = compute_bounds(m);
  EXPECT_EQ(b.min.x, -1.0);
  EXPECT_EQ(b.max.z, 1.0);
  EXPECT_NEAR(b.diagonal(), std::sqrt(12.0), 1e-12);
  EXPECT_NEAR(surface_area(m), 24.0, 1e-12) << "cube area";
  // 12 edges of length 2 and 6 face diagonals of length 2 sqrt 2.
  EXPECT_NEAR(mean_edge_length(m), (12 * 2.0 + 6 * 2 * std::sqrt(2.0)) / 18, 1e-12);
  PointCloud empty;
  EXPECT_TRUE(compute_bounds(empty).empty()) << "bounds of nothing must be empty";
}

}  // namespace
}  // namespace scanrig
