#include "mesh/topology.h"

#include <gtest/gtest.h>

#include "mesh/openmesh_adapter.h"
#include "mesh/primitives.h"

namespace scanrig {
namespace {

TriangleMesh append(TriangleMesh a, const TriangleMesh& b, Vec3 offset) {
  const int32_t n = a.vertex_count();
  for (const Vec3& p : b.positions) a.positions.push_back(p + offset);
  for (Face t : b.faces) a.faces.push_back({t[0] + n, t[1] + n, t[2] + n});
  return a;
}

TEST(Topology, TwoSpheresAreTwoClosedComponents) {
  const TriangleMesh s = icosphere(2);
  const TriangleMesh m = append(s, s, {5, 0, 0});
  const ComponentLabels c = connected_components(m);
  ASSERT_EQ(c.count, 2) << "two disjoint spheres";
  EXPECT_EQ(c.faces_per_component[0], s.face_count());
  EXPECT_EQ(c.face_component.front(), 0);
  EXPECT_EQ(c.face_component.back(), 1);
  EXPECT_EQ(c.vertex_component[s.vertex_count()], 1) << "first vertex of the second sphere";
  const TopologyReport r = analyze_topology(m);
  EXPECT_TRUE(r.closed_manifold());
  EXPECT_EQ(r.euler_characteristic, 4) << "two spheres: chi = 2 + 2";
  EXPECT_EQ(r.genus, 0);
}

TEST(Topology, BowtieVertexIsNonManifoldButEdgesAreFine) {
  // Two triangles sharing only vertex 0.
  TriangleMesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {-1, 0, 0}, {-1, -1, 0}};
  m.faces = {{0, 1, 2}, {0, 3, 4}};
  const TopologyReport r = analyze_topology(m);
  EXPECT_TRUE(r.edge_manifold()) << "no edge has more than two faces";
  EXPECT_EQ(r.non_manifold_vertex_count, 1) << "vertex 0 is a bowtie";
  EXPECT_EQ(non_manifold_vertices(m), std::vector<int32_t>{0});
  EXPECT_EQ(r.boundary_edge_count, 6);
  EXPECT_EQ(r.boundary_loop_count, 2);
  EXPECT_EQ(r.genus, -1) << "genus is undefined for a non-manifold mesh";
  EXPECT_EQ(connected_components(m, Connectivity::kSharedVertex).count, 1);
  EXPECT_EQ(connected_components(m, Connectivity::kSharedEdge).count, 2)
      << "across edges the two wings are separate";
}

TEST(Topology, EdgeWithThreeFacesIsNonManifold) {
  TriangleMesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}};
  m.faces = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};
  const TopologyReport r = analyze_topology(m);
  EXPECT_EQ(r.non_manifold_edge_count, 1) << "edge 0-1 has three faces";
  EXPECT_FALSE(r.manifold());
  const EdgeTopology t = build_edge_topology(m);
  ASSERT_EQ(t.edges[0], (Edge{0, 1}));
  EXPECT_EQ(t.incident_face_count(0), 3);
  // OpenMesh refuses the third face; the adapter says which one, or skips it when asked.
  const auto om = to_openmesh(m);
  ASSERT_FALSE(om.ok()) << "OpenMesh should refuse a complex edge";
  EXPECT_NE(std::string(om.status().message()).find("triangle 2"), std::string::npos)
      << om.status();
  const auto skipped = to_openmesh(m, {.skip_non_manifold_faces = true});
  ASSERT_TRUE(skipped.ok());
  EXPECT_EQ(skipped->skipped_faces, 1);
  EXPECT_EQ(skipped->source_face, (std::vector<int32_t>{0, 1}));
}

TEST(Topology, SphereWithAHoleHasOneBoundaryLoop) {
  TriangleMesh m = icosphere(2);
  // Remove all faces around vertex 0: a hole bounded by its link (5 edges on an icosphere
  // vertex of valence 5).
  std::vector<Face> kept;
  for (const Face& t : m.faces) {
    if (t[0] != 0 && t[1] != 0 && t[2] != 0) kept.push_back(t);
  }
  ASSERT_EQ(kept.size() + 5, m.faces.size());
  m.faces = kept;
  const TopologyReport r = analyze_topology(m);
  EXPECT_FALSE(r.closed());
  EXPECT_EQ(r.boundary_edge_count, 5);
  EXPECT_EQ(r.boundary_loop_count, 1);
  EXPECT_EQ(r.isolated_vertex_count, 1) << "vertex 0 is no longer used";
  EXPECT_EQ(r.genus, 0) << "a disc is genus 0";
  EXPECT_TRUE(r.manifold());
  const EdgeTopology topo = build_edge_topology(m);
  const auto loops = boundary_loops(m, topo);
  ASSERT_EQ(loops.size(), 1u);
  EXPECT_EQ(loops[0].size(), 5u) << "the hole's loop visits its 5 vertices";
}

TEST(Topology, FlippedFaceIsReportedAsInconsistentOrientation) {
  TriangleMesh m = icosphere(1);
  std::swap(m.faces[3][0], m.faces[3][1]);
  const TopologyReport r = analyze_topology(m);
  EXPECT_EQ(r.inconsistent_orientation_edge_count, 3) << "all three edges of the flipped face";
  EXPECT_EQ(r.genus, -1);
}

TEST(Topology, TorusHasGenusOneAndEdgeAdjacencyIsComplete) {
  const TriangleMesh m = torus(1, 0.3, 12, 8);
  const EdgeTopology t = build_edge_topology(m);
  EXPECT_EQ(t.edge_count(), m.face_count() * 3 / 2) << "closed mesh: E = 3F/2";
  for (int32_t f = 0; f < m.face_count(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const Edge e = t.edges[t.face_edges[f][k]];
      const int32_t a = m.faces[f][k], b = m.faces[f][(k + 1) % 3];
      ASSERT_EQ(e, (Edge{std::min(a, b), std::max(a, b)})) << "face " << f << " corner " << k;
    }
  }
  EXPECT_EQ(analyze_topology(m).genus, 1);
}

TEST(OpenMeshAdapter, RoundTripsAManifoldMesh) {
  const TriangleMesh m = torus(1, 0.3, 12, 8);
  auto om = to_openmesh(m);
  ASSERT_TRUE(om.ok()) << om.status();
  EXPECT_EQ(om->mesh.n_faces(), m.faces.size());
  EXPECT_EQ(om->mesh.n_edges(), static_cast<size_t>(m.face_count() * 3 / 2));
  const TriangleMesh back = from_openmesh(om->mesh, false);
  ASSERT_EQ(back.positions, m.positions);
  // OpenMesh may rotate a face's corners; compare as cyclic triples.
  ASSERT_EQ(back.faces.size(), m.faces.size());
  for (size_t f = 0; f < m.faces.size(); ++f) {
    Face a = back.faces[f];
    while (a[0] != m.faces[f][0]) a = {a[1], a[2], a[0]};
    ASSERT_EQ(a, m.faces[f]) << "face " << f;
  }
}

}  // namespace
}  // namespace scanrig
