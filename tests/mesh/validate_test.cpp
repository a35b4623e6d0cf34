#include "mesh/validate.h"

#include <gtest/gtest.h>

#include <limits>

namespace scanrig {
namespace {

TriangleMesh one_triangle() {
  TriangleMesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  m.faces = {{0, 1, 2}};
  return m;
}

TEST(Validate, AcceptsAGoodTriangle) { EXPECT_TRUE(validate_mesh(one_triangle()).ok()); }

TEST(Validate, RejectsEachKindOfBadMeshWithAMessageThatNamesIt) {
  TriangleMesh m = one_triangle();
  m.faces[0][2] = 7;
  Status s = validate_mesh(m);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("vertex 7"), std::string_view::npos) << s;

  m = one_triangle();
  m.positions[1].y = std::numeric_limits<double>::quiet_NaN();
  s = validate_mesh(m);
  EXPECT_NE(s.message().find("vertex 1"), std::string_view::npos) << s;

  m = one_triangle();
  m.faces[0] = {0, 0, 2};
  EXPECT_FALSE(validate_mesh(m).ok()) << "a face that repeats a vertex must be rejected";

  EXPECT_FALSE(validate_mesh(TriangleMesh{}).ok()) << "an empty mesh must be rejected";

  m = one_triangle();
  m.normals = {{0, 0, 1}};
  EXPECT_FALSE(validate_mesh(m).ok()) << "one normal for three vertices must be rejected";

  GeometryLimits tight;
  tight.max_vertices = 2;
  EXPECT_EQ(validate_mesh(one_triangle(), tight).code(), absl::StatusCode::kResourceExhausted);
}

}  // namespace
}  // namespace scanrig
