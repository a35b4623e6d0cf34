#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <limits>

#include "io/obj_io.h"
#include "io/ply_io.h"
#include "mesh/normals.h"
#include "mesh/primitives.h"
#include "mesh/subdivide.h"

namespace scanrig {
namespace {

TriangleMesh attributed_mesh() {
  TriangleMesh m = icosphere(2, 0.8);
  compute_vertex_normals(m);
  m.colors.resize(m.positions.size());
  std::vector<double> d(m.positions.size());
  for (int32_t i = 0; i < m.vertex_count(); ++i) {
    m.colors[i] = {static_cast<uint8_t>(i % 256), static_cast<uint8_t>((3 * i) % 256), 7, 200};
    d[i] = 1e-3 * i + 1.0 / 3.0;
  }
  m.scalars["displacement_m"] = d;
  return m;
}

void expect_same(const TriangleMesh& a, const TriangleMesh& b, const char* what) {
  ASSERT_EQ(a.positions.size(), b.positions.size()) << what;
  for (size_t i = 0; i < a.positions.size(); ++i) {
    ASSERT_EQ(a.positions[i], b.positions[i])
        << what << ": position " << i << " differs: " << a.positions[i].x << " vs "
        << b.positions[i].x;
  }
  ASSERT_EQ(a.faces, b.faces) << what << ": faces differ";
  ASSERT_EQ(a.normals, b.normals) << what << ": normals differ";
  ASSERT_EQ(a.colors, b.colors) << what << ": colours differ";
  ASSERT_EQ(a.scalars, b.scalars) << what << ": scalars differ";
}

TEST(Ply, BinaryAndAsciiRoundTripsAreExactInDoublePrecision) {
  const TriangleMesh m = attributed_mesh();
  for (bool binary : {true, false}) {
    auto bytes = write_ply(m, {.binary = binary, .double_precision = true});
    ASSERT_TRUE(bytes.ok()) << bytes.status();
    auto back = read_ply(*bytes);
    ASSERT_TRUE(back.ok()) << back.status();
    ASSERT_TRUE(back->is_mesh());
    expect_same(m, back->mesh, binary ? "binary" : "ascii");
  }
}

TEST(Ply, Float32RoundTripIsExactAfterTheFirstWrite) {
  // The first float32 write rounds doubles; from then on write -> read must be the identity,
  // in binary and in ASCII (shortest round-trip decimal, parsed as float).
  for (bool binary : {true, false}) {
    auto first = read_ply(*write_ply(attributed_mesh(), {.binary = binary}));
    ASSERT_TRUE(first.ok()) << first.status();
    const double err = distance(first->mesh.positions[5], attributed_mesh().positions[5]);
    EXPECT_LT(err, 1e-7) << "float32 rounding error too large";
    auto bytes = write_ply(first->mesh, {.binary = binary});
    ASSERT_TRUE(bytes.ok()) << bytes.status();
    auto second = read_ply(*bytes);
    ASSERT_TRUE(second.ok()) << second.status();
    expect_same(first->mesh, second->mesh, binary ? "binary float" : "ascii float");
  }
}

TEST(Ply, PointCloudWithoutFaces) {
  PointCloud c;
  c.positions = {{1, 2, 3}, {4, 5, 6}};
  c.normals = {{0, 0, 1}, {1, 0, 0}};
  auto bytes = write_ply(c);
  ASSERT_TRUE(bytes.ok());
  auto back = read_ply(*bytes);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_FALSE(back->is_mesh()) << "no faces: a point cloud";
  EXPECT_EQ(back->cloud.positions, c.positions);
  EXPECT_EQ(back->cloud.normals, c.normals);
}

// Appends v's bytes to s, most significant first when big_endian.
template <typename T>
void put_value(std::string& s, T v, bool big_endian) {
  char b[sizeof v];
  std::memcpy(b, &v, sizeof v);
  if (big_endian) std::reverse(b, b + sizeof v);
  s.append(b, sizeof v);
}

std::string be_ply() {
  // Big-endian, double xyz, a quad with ushort count and uint indices, an extra element.
  std::string s =
      "ply\r\nformat binary_big_endian 1.0\r\ncomment made by hand\r\nelement vertex 4\r\n"
      "property double x\r\nproperty double y\r\nproperty double z\r\nproperty float quality\r\n"
      "element face 1\r\nproperty ushort intensity\r\nproperty list ushort uint vertex_index\r\n"
      "element edge 1\r\nproperty int vertex1\r\nproperty int vertex2\r\nend_header\r\n";
  auto put = [&](auto v) { put_value(s, v, true); };
  const double xyz[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  for (int i = 0; i < 4; ++i) {
    for (double v : xyz[i]) put(v);
    put(static_cast<float>(i) * 0.5f);
  }
  put(uint16_t{9});
  put(uint16_t{4});
  for (uint32_t i : {0u, 1u, 2u, 3u}) put(i);
  put(int32_t{0});
  put(int32_t{1});
  return s;
}

TEST(Ply, ReadsBigEndianPolygonsAndExtraProperties) {
  auto r = read_ply(be_ply());
  ASSERT_TRUE(r.ok()) << r.status();
  const TriangleMesh& m = r->mesh;
  ASSERT_EQ(m.vertex_count(), 4);
  EXPECT_EQ(m.positions[2], (Vec3{1, 1, 0}));
  ASSERT_EQ(m.face_count(), 2) << "a quad is fanned into two triangles";
  EXPECT_EQ(m.faces[0], (Face{0, 1, 2}));
  EXPECT_EQ(m.faces[1], (Face{0, 2, 3}));
  ASSERT_TRUE(m.scalars.count("quality")) << "a float vertex property becomes a scalar";
  EXPECT_EQ(m.scalars.at("quality")[3], 1.5);
}

// The common scanner layout (float xyz, uchar colours, a float scalar; uchar count, int
// indices), in either byte order; `bad_index` makes the last face refer to vertex 7 of 4.
std::string common_layout_ply(bool big_endian, bool bad_index = false) {
  std::string s = std::string("ply\nformat ") +
                  (big_endian ? "binary_big_endian" : "binary_little_endian") +
                  " 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                  "property float z\nproperty uchar red\nproperty uchar green\n"
                  "property uchar blue\nproperty float quality\nelement face 3\n"
                  "property list uchar int vertex_indices\nend_header\n";
  auto put = [&](auto v) { put_value(s, v, big_endian); };
  const float xyz[4][3] = {{0, 0, 0}, {1, 0, 0.25f}, {1, 1, 0}, {0, 1, -0.5f}};
  for (int i = 0; i < 4; ++i) {
    for (float v : xyz[i]) put(v);
    for (int c = 0; c < 3; ++c) put(static_cast<uint8_t>(40 * i + c));
    put(static_cast<float>(i) * 0.5f);
  }
  put(uint8_t{4});  // a quad
  for (int32_t i : {0, 1, 2, 3}) put(i);
  put(uint8_t{3});  // repeats a vertex: dropped
  for (int32_t i : {0, 0, 1}) put(i);
  put(uint8_t{3});
  for (int32_t i : {3, 2, bad_index ? 7 : 1}) put(i);
  return s;
}

TEST(Ply, CommonBinaryLayoutReadsTheSameInBothByteOrders) {
  // Little-endian takes the reader's offset path, big-endian its general one.
  const auto little = read_ply(common_layout_ply(false));
  const auto big = read_ply(common_layout_ply(true));
  ASSERT_TRUE(little.ok()) << little.status();
  ASSERT_TRUE(big.ok()) << big.status();
  const TriangleMesh& a = little->mesh;
  const TriangleMesh& b = big->mesh;
  ASSERT_EQ(a.vertex_count(), 4);
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.positions[3], (Vec3{0, 1, -0.5}));
  ASSERT_EQ(a.colors.size(), 4u);
  ASSERT_EQ(b.colors.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(a.colors[i].r, b.colors[i].r);
    EXPECT_EQ(a.colors[i].g, b.colors[i].g);
    EXPECT_EQ(a.colors[i].b, b.colors[i].b);
  }
  EXPECT_EQ(a.colors[2].g, 81);
  EXPECT_EQ(a.scalars.at("quality"), b.scalars.at("quality"));
  EXPECT_EQ(a.faces, b.faces);
  ASSERT_EQ(a.face_count(), 3) << "the quad fanned, the degenerate triangle dropped";
  EXPECT_EQ(a.faces[2], (Face{3, 2, 1}));
  // An error in that layout is worded as the general reader words it.
  const auto bad = read_ply(common_layout_ply(false, true));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(std::string(bad.status().message()).find("PLY face 2 refers to vertex 7"),
            std::string::npos)
      << bad.status();
}

TEST(Ply, RejectsMalformedInputWithAMessage) {
  const std::string good = *write_ply(icosphere(1));
  struct Case {
    std::string name, bytes, expect;
  };
  std::string huge = good;
  huge.replace(huge.find("element vertex 42"), 17, "element vertex 4200000000000");
  std::string lie = good;
  lie.replace(lie.find("element face 80"), 15, "element face 800");
  std::string oob = *write_ply(icosphere(1), {.binary = false});
  oob.replace(oob.rfind("\n3 "), std::string::npos, "\n3 99 1 2\n");
  std::string nan = *write_ply(icosphere(1), {.binary = false});
  const size_t first = nan.find("end_header\n") + 11;
  nan.replace(first, nan.find(' ', first) - first, "nan");
  const Case cases[] = {
      {"empty", "", "empty"},
      {"garbage", "hello world\n\x01\x02", "not a PLY"},
      {"no end_header", "ply\nformat ascii 1.0\nelement vertex 1\n", "end_header"},
      {"huge count", huge, "limit"},
      {"count larger than the data", lie, "promises"},
      {"index out of range", oob, "vertex 99"},
      {"nan coordinate", nan, "vertex"},
      {"bad format", "ply\nformat binary_middle_endian 1.0\nend_header\n", "format"},
      {"no xyz", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n",
       "x, y, z"},
      {"no vertex", "ply\nformat ascii 1.0\nend_header\n", "no vertex"},
  };
  for (const Case& c : cases) {
    auto r = read_ply(c.bytes);
    ASSERT_FALSE(r.ok()) << c.name << " was accepted";
    EXPECT_NE(std::string(r.status().message()).find(c.expect), std::string::npos)
        << c.name << ": message '" << r.status().message() << "' should mention " << c.expect;
  }
}

TEST(Ply, EveryTruncationIsAnErrorNotACrash) {
  const std::string good = *write_ply(attributed_mesh());
  const std::string ascii = *write_ply(icosphere(1), {.binary = false});
  for (const std::string* s : {&good, &ascii}) {
    for (size_t len = 0; len + 1 < s->size(); len += std::max<size_t>(1, s->size() / 997)) {
      auto r = read_ply(std::string_view(*s).substr(0, len));
      // An ASCII file cut inside the last number parses as a valid (shorter) number: allowed.
      if (s == &ascii && len + 3 >= s->size()) continue;
      EXPECT_FALSE(r.ok()) << "truncated at " << len << " of " << s->size() << " was accepted";
    }
  }
}

TEST(Obj, RoundTripWithSeamAwareUvsAndNormals) {
  // Subdividing a mesh with a UV seam gives several UVs per seam vertex.
  TriangleMesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0.5}};
  m.faces = {{0, 1, 2}, {2, 1, 3}};
  m.uvs = {{0, 0}, {0.4, 0}, {0, 0.4}, {0.6, 0.6}, {1, 0.6}, {0.6, 1}};
  m.uv_faces = {{0, 1, 2}, {5, 4, 3}};
  m = subdivide(m, 2);
  compute_vertex_normals(m);
  auto bytes = write_obj(m, {.double_precision = true});
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  auto back = read_obj(*bytes);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->positions, m.positions);
  EXPECT_EQ(back->faces, m.faces);
  EXPECT_EQ(back->uvs, m.uvs);
  EXPECT_EQ(back->uv_faces, m.uv_faces);
  ASSERT_EQ(back->normals.size(), m.normals.size());
  for (size_t i = 0; i < m.normals.size(); ++i) {
    EXPECT_NEAR(distance(back->normals[i], m.normals[i]), 0, 1e-15) << "normal " << i;
  }
}

TEST(Obj, ReadsCornerFormsNegativeIndicesAndPolygons) {
  const std::string obj =
      "# comment\nmtllib x.mtl\no thing\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
      "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\ng group\nusemtl m\ns off\n"
      "f -4/-4/1 -3/-3/1 -2/-2/1 -1/-1/1\n";
  auto r = read_obj(obj);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->face_count(), 2) << "quad fanned to two triangles";
  EXPECT_EQ(r->faces[1], (Face{0, 2, 3}));
  EXPECT_EQ(r->uv_faces[1], (Face{0, 2, 3}));
  EXPECT_EQ(r->normals[2], (Vec3{0, 0, 1}));
  auto plain = read_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1//1 2//1 3//1\nvn 0 0 1\n");
  EXPECT_FALSE(plain.ok()) << "a normal used before it is defined must be rejected";
  auto no_uv = read_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  ASSERT_TRUE(no_uv.ok()) << no_uv.status();
  EXPECT_FALSE(no_uv->has_uvs());
}

TEST(Obj, RejectsMalformedInputWithALineNumber) {
  struct Case {
    const char* name;
    std::string bytes;
    const char* expect;
  };
  const Case cases[] = {
      {"empty", "", "empty"},
      {"no faces", "v 0 0 0\n", "no (non-degenerate) faces"},
      {"index out of range", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "line 4"},
      {"zero index", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "vertex 0"},
      {"nan", "v 0 nan 0\n", "line 1"},
      {"garbage number", "v 0 0x 0\n", "malformed"},
      {"two-corner face", "v 0 0 0\nv 1 0 0\nf 1 2\n", "at least 3"},
      {"bad corner", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/2/3/4 2 3\n", "malformed face corner"},
      {"huge", "v 1e999 0 0\n", "malformed"},
  };
  for (const Case& c : cases) {
    auto r = read_obj(c.bytes);
    ASSERT_FALSE(r.ok()) << c.name << " was accepted";
    EXPECT_NE(std::string(r.status().message()).find(c.expect), std::string::npos)
        << c.name << ": '" << r.status().message() << "' should mention '" << c.expect << "'";
  }
  IoLimits small;
  small.geometry.max_vertices = 2;
  auto capped = read_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", small);
  EXPECT_EQ(capped.status().code(), absl::StatusCode::kResourceExhausted);
}

}  // namespace
}  // namespace scanrig
