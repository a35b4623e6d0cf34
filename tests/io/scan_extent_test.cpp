// The extent check at decode: a clean scan is left exactly as read; far outliers and over-long
// triangles are cut with every per-vertex attribute following its vertex; a scan that is mostly
// outliers, or in millimetres, is refused with the measurement in the message.
#include "io/scan_extent.h"

#include <gtest/gtest.h>

#include <cmath>

#include "mesh/primitives.h"
#include "mesh/validate.h"

namespace scanrig {
namespace {

// A 0.9 m sphere (a person's radius) of 5120 triangles, with a colour and a scalar per vertex
// that encode the vertex's original position, so a test can check they followed it.
Scan sphere_scan() {
  Scan scan;
  scan.mesh = icosphere(4, 0.9);
  const int32_t n = scan.mesh.vertex_count();
  scan.mesh.colors.resize(n);
  std::vector<double> x(n);
  for (int32_t i = 0; i < n; ++i) {
    scan.mesh.colors[i] = {static_cast<uint8_t>(i % 251), 0, 0, 255};
    x[i] = scan.mesh.positions[i].x;
  }
  scan.mesh.scalars["x"] = x;
  return scan;
}

TEST(ScanExtent, CleanScanIsLeftExactlyAsRead) {
  Scan scan = sphere_scan();
  const TriangleMesh before = scan.mesh;
  auto report = bound_scan_extent(scan);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_FALSE(report->cut());
  EXPECT_EQ(scan.mesh.positions.size(), before.positions.size());
  EXPECT_EQ(scan.mesh.faces, before.faces);
  EXPECT_NEAR(report->robust_radius_m, 0.9, 1e-3) << "every vertex is 0.9 m from the centre";
  EXPECT_NEAR(report->extent_m, 0.9 * 2 * std::sqrt(3.0), 0.01) << "the box of the sphere";
}

TEST(ScanExtent, FarOutliersAreCutWithTheirTrianglesAndAttributesFollow) {
  Scan scan = sphere_scan();
  const int32_t n = scan.mesh.vertex_count();
  // Three vertices thrown 300 m away, as flipped bytes in a Draco stream do.
  for (int32_t v : {5, 77, 1000}) scan.mesh.positions[v] = {300.0 + v, -250.0, 120.0};
  int64_t faces_using = 0;
  for (const Face& f : scan.mesh.faces) {
    faces_using += (f[0] == 5 || f[1] == 5 || f[2] == 5 || f[0] == 77 || f[1] == 77 || f[2] == 77 ||
                    f[0] == 1000 || f[1] == 1000 || f[2] == 1000);
  }
  const int64_t faces_before = scan.mesh.face_count();
  auto report = bound_scan_extent(scan);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->far_outlier_vertices, 3);
  EXPECT_EQ(report->removed_triangles, faces_using);
  EXPECT_EQ(report->spurious_triangles, 0);
  EXPECT_EQ(report->removed_vertices, 3);
  EXPECT_EQ(scan.mesh.vertex_count(), n - 3);
  EXPECT_EQ(scan.mesh.face_count(), faces_before - faces_using);
  EXPECT_TRUE(validate_mesh(scan.mesh).ok());
  EXPECT_LT(report->extent_m, 3.2) << "the box is the sphere's again";
  // Every kept vertex still carries its own colour and scalar.
  const std::vector<double>& x = scan.mesh.scalars.at("x");
  ASSERT_EQ(x.size(), scan.mesh.positions.size());
  ASSERT_EQ(scan.mesh.colors.size(), scan.mesh.positions.size());
  for (int32_t i = 0; i < scan.mesh.vertex_count(); ++i) {
    ASSERT_EQ(x[i], scan.mesh.positions[i].x) << "vertex " << i << " kept its scalar";
    EXPECT_LT(norm(scan.mesh.positions[i]), 0.91);
  }
}

TEST(ScanExtent, TrianglesJoiningFarApartVerticesAreCut) {
  Scan scan = sphere_scan();
  // Corrupted connectivity: two triangles across the sphere (1.8 m edges, 2 radii).
  const int32_t top = 0, bottom = 3;  // icosphere corners (0, +-1, ..) scaled: far apart
  ASSERT_GT(norm(scan.mesh.positions[top] - scan.mesh.positions[bottom]), 0.9);
  scan.mesh.faces[10] = {top, bottom, scan.mesh.faces[10][2]};
  scan.mesh.faces[11] = {bottom, top, scan.mesh.faces[11][0]};
  const int32_t n = scan.mesh.vertex_count();
  auto report = bound_scan_extent(scan);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->far_outlier_vertices, 0);
  EXPECT_EQ(report->spurious_triangles, 2);
  EXPECT_EQ(report->removed_triangles, 2);
  EXPECT_EQ(scan.mesh.vertex_count(), n) << "every vertex is still used by another triangle";
  for (const Face& f : scan.mesh.faces) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_LT(norm(scan.mesh.positions[f[k]] - scan.mesh.positions[f[(k + 1) % 3]]), 0.45);
    }
  }
}

TEST(ScanExtent, AScanThatIsMostlyOutliersIsRefusedWithTheCounts) {
  Scan scan = sphere_scan();
  // 3 % of the vertices thrown away: more than the 1 % a cut may take.
  for (int32_t v = 0; v < scan.mesh.vertex_count(); v += 33) {
    scan.mesh.positions[v] = {400.0, 0.0, v * 0.01};
  }
  auto report = bound_scan_extent(scan);
  ASSERT_FALSE(report.ok());
  EXPECT_EQ(report.status().code(), absl::StatusCode::kInvalidArgument);
  const std::string message(report.status().message());
  EXPECT_NE(message.find("not one compact subject"), std::string::npos) << message;
  EXPECT_NE(message.find("vertices"), std::string::npos) << message;
  EXPECT_NE(message.find("extent."), std::string::npos) << "names the settings: " << message;
}

TEST(ScanExtent, AScanInMillimetresIsRefusedAsSuch) {
  Scan scan = sphere_scan();
  for (Vec3& p : scan.mesh.positions) p = 1000.0 * p;  // 1.8 m read as 1800 "m"... within 1 km
  auto report = bound_scan_extent(scan);
  ASSERT_FALSE(report.ok());
  EXPECT_NE(std::string(report.status().message()).find("millimetres"), std::string::npos)
      << report.status();
}

TEST(ScanExtent, PointCloudOutliersAreCutWithTheirNormals) {
  Scan scan;
  scan.kind = Scan::Kind::kPointCloud;
  const TriangleMesh sphere = icosphere(4, 0.9);
  scan.cloud.positions = sphere.positions;
  scan.cloud.normals = sphere.positions;
  for (Vec3& nrm : scan.cloud.normals) nrm = nrm / norm(nrm);
  scan.cloud.positions[9] = {0, 500, 0};
  auto report = bound_scan_extent(scan);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->far_outlier_vertices, 1);
  EXPECT_EQ(report->removed_vertices, 1);
  ASSERT_EQ(scan.cloud.normals.size(), scan.cloud.positions.size());
  for (size_t i = 0; i < scan.cloud.positions.size(); ++i) {
    EXPECT_NEAR(dot(scan.cloud.normals[i], scan.cloud.positions[i] / 0.9), 1.0, 1e-9);
  }
}

TEST(ScanExtent, SettingsAreValidated) {
  ScanExtentSettings s;
  EXPECT_TRUE(s.validate().ok());
  s.far_outlier_factor = 0.5;
  EXPECT_FALSE(s.validate().ok());
  s = {};
  s.max_cut_fraction = 1.5;
  EXPECT_FALSE(s.validate().ok());
  s = {};
  s.radius_quantile = std::nan("");
  EXPECT_FALSE(s.validate().ok());
}

}  // namespace
}  // namespace scanrig
