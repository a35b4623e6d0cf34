#include "mesh/subdivide.h"

#include <gtest/gtest.h>

#include "mesh/normals.h"
#include "mesh/primitives.h"
#include "mesh/topology.h"
#include "mesh/validate.h"

namespace scanrig {
namespace {

TEST(Subdivide, ExactCountsAndEulerCharacteristicOverLevels) {
  for (const TriangleMesh& base : {icosphere(0), torus(1, 0.3, 8, 6), capsule()}) {
    std::vector<SubdivisionStep> steps;
    const TriangleMesh fine = subdivide(base, 3, &steps);
    ASSERT_EQ(steps.size(), 3u);
    TriangleMesh level = base;
    const int64_t chi = analyze_topology(base).euler_characteristic;
    for (int l = 0; l < 3; ++l) {
      const int64_t e = analyze_topology(level).edge_count;
      const TriangleMesh next = subdivide_once(level);
      EXPECT_EQ(next.vertex_count(), level.vertex_count() + e) << "V' = V + E at level " << l;
      EXPECT_EQ(next.face_count(), 4 * level.face_count()) << "F' = 4F at level " << l;
      EXPECT_EQ(static_cast<int64_t>(steps[l].edge_of_new_vertex.size()), e);
      const TopologyReport r = analyze_topology(next);
      EXPECT_EQ(r.euler_characteristic, chi) << "subdivision changed the topology";
      EXPECT_TRUE(r.closed_manifold() && r.consistently_oriented()) << "level " << l + 1;
      level = next;
    }
    EXPECT_EQ(level.positions, fine.positions) << "subdivide(3) != 3 x subdivide_once";
  }
}

TEST(Subdivide, NewVerticesAreEdgeMidpointsAndChildrenFollowTheDocumentedOrder) {
  const TriangleMesh base = icosphere(1);
  SubdivisionStep step;
  const TriangleMesh fine = subdivide_once(base, &step);
  for (size_t i = 0; i < step.edge_of_new_vertex.size(); ++i) {
    const Edge e = step.edge_of_new_vertex[i];
    const Vec3 mid = 0.5 * (base.positions[e[0]] + base.positions[e[1]]);
    ASSERT_EQ(fine.positions[base.vertex_count() + i], mid) << "new vertex " << i;
  }
  for (int32_t f = 0; f < base.face_count(); ++f) {
    for (int k = 0; k < 3; ++k) {
      ASSERT_EQ(fine.faces[4 * f + k][0], base.faces[f][k]) << "child corner of face " << f;
    }
  }
}

TEST(Subdivide, CarriesAttributesAndKeepsUvSeamsSeparate) {
  // Two triangles sharing edge 1-2; the UV layout cuts that edge (a seam): each triangle has
  // its own two UVs for it.
  TriangleMesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  m.faces = {{0, 1, 2}, {2, 1, 3}};
  m.uvs = {{0, 0}, {0.4, 0}, {0, 0.4}, {0.6, 0.6}, {1, 0.6}, {0.6, 1}};
  m.uv_faces = {{0, 1, 2}, {5, 4, 3}};
  m.normals = {{0, 0, 1}, {0, 0, 1}, {0, 1, 0}, {0, 0, 1}};
  m.colors = {{0, 0, 0, 255}, {200, 100, 50, 255}, {10, 10, 10, 255}, {0, 0, 0, 255}};
  m.scalars["d"] = {0, 1, 2, 3};
  m.skin.resize(4);
  m.skin[1] = {{1, 2, 3, 4}, {0.4, 0.3, 0.2, 0.1}};
  m.skin[2] = {{5, 1, 0, 0}, {0.9, 0.1, 0, 0}};
  for (int i : {0, 3}) m.skin[i] = {{0, 0, 0, 0}, {1, 0, 0, 0}};
  ASSERT_TRUE(validate_mesh(m).ok());

  SubdivisionStep step;
  const TriangleMesh s = subdivide_once(m, &step);
  ASSERT_TRUE(validate_mesh(s).ok()) << validate_mesh(s);
  EXPECT_EQ(s.vertex_count(), 4 + 5);
  // 6 UVs + UV edges: 3 per UV triangle, none shared (the seam splits the only shared edge).
  EXPECT_EQ(s.uvs.size(), 6u + 6u) << "a seam edge must get two UV midpoints";
  int32_t e12 = -1;
  for (size_t i = 0; i < step.edge_of_new_vertex.size(); ++i) {
    if (step.edge_of_new_vertex[i] == Edge{1, 2}) e12 = 4 + static_cast<int32_t>(i);
  }
  ASSERT_GE(e12, 0);
  EXPECT_NEAR(s.normals[e12].y, std::sqrt(0.5), 1e-12) << "normal averaged and renormalised";
  EXPECT_NEAR(norm(s.normals[e12]), 1, 1e-12);
  EXPECT_EQ(s.colors[e12], (Rgba8{105, 55, 30, 255}));
  EXPECT_EQ(s.scalars.at("d")[e12], 1.5);
  // Skin of the midpoint of 1-2: bone 5 0.45, bone 1 0.25, bone 2 0.15, bone 3 0.1, bone 4
  // 0.05 dropped, renormalised over 0.95.
  const SkinInfluences& w = s.skin[e12];
  EXPECT_EQ(w.bone[0], 5);
  EXPECT_EQ(w.bone[1], 1);
  EXPECT_EQ(w.bone[3], 3);
  EXPECT_NEAR(w.weight[0], 0.45 / 0.95, 1e-12);
  EXPECT_NEAR(w.weight[0] + w.weight[1] + w.weight[2] + w.weight[3], 1, 1e-12);
  // Children of the first triangle use UV midpoints of its own UVs only.
  for (int c = 0; c < 4; ++c) {
    for (int32_t uv : s.uv_faces[c]) {
      EXPECT_LE(s.uvs[uv].x + s.uvs[uv].y, 0.4 + 1e-12) << "UV from the other chart side";
    }
  }
}

}  // namespace
}  // namespace scanrig
