#include <gtest/gtest.h>

#include <unistd.h>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>

#include "core/file_io.h"
#include "io/draco_io.h"
#include "io/mesh_file.h"
#include "mesh/measure.h"
#include "mesh/normals.h"
#include "mesh/primitives.h"
#include "mesh/subdivide.h"
#include "mesh/topology.h"
#include "support/test_data.h"

namespace scanrig {
namespace {

TEST(Draco, DefaultSettingsAreValidAndBadOnesAreRejected) {
  EXPECT_TRUE(DracoEncodeSettings{}.validate().ok());
  EXPECT_FALSE(DracoEncodeSettings{.position_quantization_bits = 31}.validate().ok());
  EXPECT_FALSE(DracoEncodeSettings{.compression_level = 11}.validate().ok());
  EXPECT_TRUE(IoLimits{}.validate().ok());
}

TEST(Draco, MeshRoundTripIsWithinQuantisationError) {
  TriangleMesh m = icosphere(3, 0.9);
  compute_vertex_normals(m);
  const int bits = 12;
  auto bytes = encode_draco(m, {.position_quantization_bits = bits});
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  auto info = inspect_draco(*bytes);
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_TRUE(info->is_mesh);
  EXPECT_EQ(info->encoder_method, 1) << "edgebreaker";
  EXPECT_EQ(info->face_count, m.face_count()) << "face count from the header";
  EXPECT_EQ(info->vertex_count, m.vertex_count()) << "encoded vertices from the header";
  auto back = decode_draco(*bytes);
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_TRUE(back->is_mesh());
  const TriangleMesh& d = back->mesh;
  ASSERT_EQ(d.vertex_count(), m.vertex_count());
  ASSERT_EQ(d.face_count(), m.face_count());
  // Edgebreaker reorders vertices: compare each decoded vertex to its nearest original, and
  // topology and area as invariants.
  const double step = compute_bounds(m).size().x / ((1 << bits) - 1);
  double worst = 0;
  for (const Vec3& p : d.positions) {
    double best = 1e300;
    for (const Vec3& q : m.positions) best = std::min(best, squared_norm(p - q));
    worst = std::max(worst, std::sqrt(best));
  }
  EXPECT_LE(worst, std::sqrt(3.0) * step) << "position error beyond one quantisation step";
  const TopologyReport r = analyze_topology(d);
  EXPECT_TRUE(r.closed_manifold() && r.consistently_oriented()) << "decoded topology changed";
  EXPECT_NEAR(surface_area(d) / surface_area(m), 1, 1e-3);
  ASSERT_EQ(d.normals.size(), d.positions.size()) << "normals were encoded";
  for (size_t i = 0; i < d.normals.size(); ++i) {
    ASSERT_GT(dot(d.normals[i], normalized(d.positions[i])), 0.999) << "normal " << i;
  }
}

TEST(Draco, UvSeamsSurviveTheRoundTrip) {
  TriangleMesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0.5}};
  m.faces = {{0, 1, 2}, {2, 1, 3}};
  m.uvs = {{0, 0}, {0.25, 0}, {0, 0.25}, {0.5, 0.5}, {1, 0.5}, {0.5, 1}};
  m.uv_faces = {{0, 1, 2}, {5, 4, 3}};
  m = subdivide(m, 3);
  auto bytes = encode_draco(m, {.uv_quantization_bits = 16});
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  auto back = decode_draco(*bytes);
  ASSERT_TRUE(back.ok()) << back.status();
  const TriangleMesh& d = back->mesh;
  EXPECT_EQ(d.vertex_count(), m.vertex_count()) << "seam points must be welded back";
  EXPECT_EQ(d.uvs.size(), m.uvs.size()) << "one UV per seam side";
  ASSERT_TRUE(d.has_uvs());
  // Every decoded corner's (vertex, UV) pair is one of the original pairs, within
  // quantisation error: edgebreaker reorders vertices and UVs, so match them by nearest value.
  std::set<std::pair<int32_t, int32_t>> pairs;
  for (int32_t f = 0; f < m.face_count(); ++f) {
    for (int k = 0; k < 3; ++k) pairs.insert({m.faces[f][k], m.uv_faces[f][k]});
  }
  auto nearest_vertex = [&](Vec3 p) {
    int32_t best = 0;
    for (int32_t i = 1; i < m.vertex_count(); ++i) {
      if (squared_norm(m.positions[i] - p) < squared_norm(m.positions[best] - p)) best = i;
    }
    return best;
  };
  auto nearest_uv = [&](Vec2 uv) {
    int32_t best = 0;
    for (int32_t i = 1; i < static_cast<int32_t>(m.uvs.size()); ++i) {
      if (norm(m.uvs[i] - uv) < norm(m.uvs[best] - uv)) best = i;
    }
    return best;
  };
  for (int32_t f = 0; f < d.face_count(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const Vec2 uv = d.uvs[d.uv_faces[f][k]];
      const int32_t u = nearest_uv(uv);
      EXPECT_LT(norm(m.uvs[u] - uv), 1e-4) << "UV beyond quantisation error";
      EXPECT_TRUE(pairs.count({nearest_vertex(d.positions[d.faces[f][k]]), u}))
          << "face " << f << " corner " << k << " got a UV from the wrong side of the seam";
    }
  }
  // Chart sides stay apart: no decoded UV triangle straddles the two sides.
  for (int32_t f = 0; f < d.face_count(); ++f) {
    int far = 0;
    for (int k = 0; k < 3; ++k)
      far += d.uvs[d.uv_faces[f][k]].x + d.uvs[d.uv_faces[f][k]].y > 0.5 + 1e-3;
    EXPECT_TRUE(far == 0 || far == 3) << "UV triangle " << f << " crosses the seam";
  }
}

TEST(Draco, PointCloudRoundTrip) {
  PointCloud c;
  for (int i = 0; i < 1000; ++i) {
    c.positions.push_back({std::sin(i * 0.1), std::cos(i * 0.37), i * 1e-3});
    c.normals.push_back(normalized(Vec3{1, i * 0.01, 0}));
  }
  auto bytes = encode_draco(c, {.position_quantization_bits = 16});
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  auto info = inspect_draco(*bytes);
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_FALSE(info->is_mesh);
  EXPECT_EQ(info->vertex_count, 1000);
  auto back = decode_draco(*bytes);
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_FALSE(back->is_mesh());
  EXPECT_EQ(back->cloud.size(), 1000);
  EXPECT_EQ(back->cloud.normals.size(), 1000u);
}

// Rewrites the edgebreaker face count (second varint after the traversal byte) to `faces`.
std::string with_face_count(const std::string& drc, uint32_t faces) {
  size_t p = 11 + 1;                                // header, traversal type
  while (static_cast<uint8_t>(drc[p]) & 0x80) ++p;  // skip the vertex count
  ++p;
  size_t q = p;
  while (static_cast<uint8_t>(drc[q]) & 0x80) ++q;
  std::string v;
  do {
    uint8_t b = faces & 0x7f;
    faces >>= 7;
    if (faces) b |= 0x80;
    v.push_back(static_cast<char>(b));
  } while (faces);
  return drc.substr(0, p) + v + drc.substr(q + 1);
}

TEST(Draco, HostileCountsAreRejectedBeforeDecoding) {
  const std::string good = *encode_draco(icosphere(2));
  ASSERT_EQ(static_cast<uint8_t>(good[8]), 1) << "expected edgebreaker";
  const std::string huge = with_face_count(good, 400'000'000);
  auto info = inspect_draco(huge);
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_EQ(info->face_count, 400'000'000) << "the patched count is what the header says";
  auto r = decode_draco(huge);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kResourceExhausted) << r.status();
  // Within the cap but absurd for a few hundred bytes.
  auto r2 = decode_draco(with_face_count(good, 1'000'000));
  ASSERT_FALSE(r2.ok());
  EXPECT_NE(std::string(r2.status().message()).find("not plausible"), std::string::npos)
      << r2.status();
  for (const char* bad : {"", "DRAC", "DRACO\x02", "DRACO\x09\x09\x01\x01\x00\x00", "PLY"}) {
    EXPECT_FALSE(decode_draco(bad).ok()) << "accepted '" << bad << "'";
  }
}

// Found by fuzz_draco: 39 bytes declaring a kd-tree point cloud of 42 points whose second
// attribute has 173 components; Draco's decoder asked for 8.3 GB before reading any value. The
// attribute declarations are checked first now; the clean point cloud above still decodes.
TEST(Draco, PointCloudWithAbsurdAttributesIsRefusedBeforeDecoding) {
  const std::string bytes(
      "\x44\x52\x41\x43\x4f\x02\x02\x00\x01\x00\x00\x2a\x00\x00\x00\x01\x03\x00\x09"
      "\x03\x00\x00\x01\x09\xad\x03\x31\x00\x01\x02\x02\x04\x01\x00\x00\x00\x41\x29"
      "\x4a",
      39);
  const auto info = inspect_draco(bytes);
  ASSERT_FALSE(info.ok());
  EXPECT_EQ(info.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(info.status().message()).find("173 components"), std::string::npos)
      << info.status();
  EXPECT_FALSE(decode_draco(bytes).ok());
}

// fuzz_draco: a bitstream-2.2 kd-tree point cloud of 42 points whose float attribute states
// 171,966,720 points of its own, for which Draco's legacy path allocated 2 GB.
TEST(Draco, LegacyKdTreePointCloudIsRefusedBeforeDecoding) {
  const std::string bytes(
      "\x44\x52\x41\x43\x4f\x02\x02\x00\x01\x02\x00\x2a\x00\x00\x00\x01\x03\x00\x09"
      "\x03\x00\x01\x00\x01\x01\x00\x01\x01\x01\x04\x01\x01\x01\x00\x00\x01\x40\x0a",
      38);
  const auto info = inspect_draco(bytes);
  ASSERT_FALSE(info.ok());
  EXPECT_EQ(info.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(info.status().message()).find("bitstream 2.2"), std::string::npos)
      << info.status();
  EXPECT_FALSE(decode_draco(bytes).ok());
}

TEST(MeshFile, WritesAndReadsByExtension) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("scanrig_io_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  TriangleMesh m = torus(1, 0.3, 24, 12);
  compute_vertex_normals(m);
  for (const char* ext : {".ply", ".obj", ".drc"}) {
    const auto path = dir / (std::string("t") + ext);
    ASSERT_TRUE(write_mesh(path, m).ok()) << ext;
    auto back = read_mesh(path);
    ASSERT_TRUE(back.ok()) << ext << ": " << back.status();
    EXPECT_EQ(back->vertex_count(), m.vertex_count()) << ext;
    EXPECT_EQ(back->face_count(), m.face_count()) << ext;
    auto bytes = read_file(path.string());
    ASSERT_TRUE(bytes.ok());
    EXPECT_EQ(*sniff_format(*bytes), *format_from_path(path)) << ext << " sniffed wrongly";
  }
  PointCloud c;
  c.positions = {{0, 0, 0}, {1, 1, 1}};
  ASSERT_TRUE(write_point_cloud(dir / "c.ply", c).ok());
  auto not_mesh = read_mesh(dir / "c.ply");
  EXPECT_FALSE(not_mesh.ok()) << "a point cloud is not a mesh";
  auto missing = read_scan(dir / "nope.ply");
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  EXPECT_FALSE(format_from_path("x.stl").ok());
  IoLimits tiny;
  tiny.max_file_bytes = 10;
  auto too_big = read_scan(dir / "t.ply", tiny);
  EXPECT_EQ(too_big.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(std::string(too_big.status().message()).find("t.ply"), std::string::npos)
      << "message names the file";
  std::filesystem::remove_all(dir);
}

// Counts the data's publishers give for each file of ../shared/data (vertex and triangle counts
// after triangulating quads; closedness and component counts where they state them).
TEST(RealData, EveryScanReadsWithTheDocumentedCounts) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  struct Expect {
    const char* file;
    int64_t vertices, faces;
    int64_t boundary_edges;  // -1: not stated
    int64_t components;      // -1: not stated
  };
  const Expect cases[] = {
      {"scans_heads/lee_perry_smith_head.obj", 8844, 2 * 8842, 0, 1},
      {"scans_heads/nefertiti_lowres.obj", 35002, 70000, 0, 1},
      {"scans_heads/demosthenes_lowres.obj", 8394, 16719, 67, 1},
      {"scans_heads/beethoven_bust.ply", 45420, 76706, 13674, 1040},
      {"scans_fullbody/zenobia_in_chains_150k.ply", 74988, 149996, 0, 4},
      {"scans_fullbody/jenner_150k.ply", 74986, 150000, 10, 4},
      {"scans_fullbody/dancing_girl_thorvaldsen.obj", 9641, 19294, 0, 2},
      {"scans_fullbody/zenobia_figure.ply", 70166, 139986, -1, -1},
      {"pairs/pair_zenobia_source.ply", 1509, 2955, 91, 1},
  };
  for (const Expect& e : cases) {
    const auto path = data / e.file;
    if (!std::filesystem::exists(path)) continue;
    auto m = read_mesh(path);
    ASSERT_TRUE(m.ok()) << m.status();
    EXPECT_EQ(m->vertex_count(), e.vertices) << e.file;
    EXPECT_EQ(m->face_count(), e.faces) << e.file;
    const TopologyReport r = analyze_topology(*m);
    if (e.boundary_edges >= 0) {
      EXPECT_EQ(r.boundary_edge_count, e.boundary_edges) << e.file;
    }
    if (e.components >= 0) {
      EXPECT_EQ(r.component_count, e.components) << e.file;
    }
  }
  for (const char* drc :
       {"scans_fullbody/zenobia_figure.drc", "scans_fullbody/dancing_girl_figure.drc"}) {
    const auto path = data / drc;
    if (!std::filesystem::exists(path)) continue;
    auto bytes = read_file(path.string());
    ASSERT_TRUE(bytes.ok());
    auto info = inspect_draco(*bytes);
    ASSERT_TRUE(info.ok()) << drc << ": " << info.status();
    auto m = read_mesh(path);
    ASSERT_TRUE(m.ok()) << m.status();
    EXPECT_EQ(m->face_count(), info->face_count) << drc << ": header face count";
    // The .drc and the .ply beside it are the same figure. Vertex counts differ (the .ply
    // splits vertices at UV seams, Draco welds equal positions), so compare faces and area.
    std::filesystem::path ply = path;
    ply.replace_extension(".ply");
    auto p = read_mesh(ply);
    ASSERT_TRUE(p.ok()) << p.status();
    EXPECT_EQ(m->face_count(), p->face_count()) << drc << " vs its .ply";
    EXPECT_NEAR(surface_area(*m) / surface_area(*p), 1, 1e-3) << drc << " vs its .ply: area";
    EXPECT_NEAR(distance(compute_bounds(*m).min, compute_bounds(*p).min), 0, 1e-3)
        << drc << " vs its .ply: bounds";
  }
}

}  // namespace
}  // namespace scanrig
