// Garments and props over synthetic bodies: the sheets are manifold with the boundaries a
// garment has, they lie outside the body, the props are closed, and a dressed subject's clean
// surface and scan say which part is body, garment and prop.
#include "synth/garment.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "mesh/normals.h"
#include "mesh/regions.h"
#include "mesh/topology.h"
#include "metrics/closest_point_index.h"
#include "model/mannequin.h"
#include "synth/synth.h"
#include "synth/synth_fixture.h"

namespace scanrig {
namespace {

using testing::mannequin;
using testing::small;

// Share of `part`'s vertices more than `depth_m` inside the closed `body` (the side of the
// closest body face's plane).
double share_inside(const TriangleMesh& part, const TriangleMesh& body, double depth_m) {
  const StatusOr<ClosestPointIndex> index = ClosestPointIndex::build(body);
  EXPECT_TRUE(index.ok()) << index.status();
  if (!index.ok()) return 1;
  const std::vector<Vec3> normals = compute_face_normals(body);
  int64_t inside = 0;
  for (const Vec3& p : part.positions) {
    const SurfaceHit hit = index->closest(p);
    if (dot(p - hit.point, normals[hit.face]) < 0 && hit.distance_m > depth_m) ++inside;
  }
  return static_cast<double>(inside) / static_cast<double>(part.positions.size());
}

struct GarmentCase {
  GarmentKind kind;
  int64_t boundary_loops;  // a tube has two, a sheet one; sleeves are two tubes
  int64_t components;
};

class GarmentTest : public ::testing::TestWithParam<GarmentCase> {};

TEST_P(GarmentTest, SheetIsManifoldOutsideTheBodyAndHidesWhatItCovers) {
  const GarmentCase c = GetParam();
  const std::string name(garment_name(c.kind));
  for (const uint64_t seed : {3u, 4u}) {
    const StatusOr<Subject> plain = make_subject(mannequin(), small(seed));
    ASSERT_TRUE(plain.ok()) << plain.status();
    const Dressing d =
        dress_body(mannequin().skeleton, plain->pose, plain->clean, c.kind, PropKind::kNone, seed);
    ASSERT_GT(d.garment.face_count(), 0) << name << ": no garment";
    EXPECT_TRUE(d.prop.positions.empty()) << name << ": a prop nobody asked for";
    const TopologyReport t = analyze_topology(d.garment);
    EXPECT_TRUE(t.manifold()) << name << " seed " << seed << ": the sheet is not manifold";
    EXPECT_TRUE(t.consistently_oriented()) << name << " seed " << seed << ": flipped triangles";
    EXPECT_EQ(t.boundary_loop_count, c.boundary_loops) << name << " seed " << seed;
    EXPECT_EQ(t.component_count, c.components) << name << " seed " << seed;
    EXPECT_EQ(d.garment.skin.size(), d.garment.positions.size()) << name << ": unskinned";
    // Outside the body it covers: no vertex more than 5 mm inside (a hand hanging into a robe
    // may touch it, hence a small allowance for the rest of the body).
    const double inside = share_inside(d.garment, plain->clean, 0.005);
    EXPECT_LE(inside, 0.005) << name << " seed " << seed << ": " << 100 * inside
                             << " % of the garment lies more than 5 mm inside the body";
    int64_t hidden = 0;
    for (const uint8_t h : d.hidden_body_faces) hidden += h;
    EXPECT_GT(hidden, plain->clean.face_count() / 50)
        << name << " seed " << seed << ": the garment hides almost nothing of the body";
    EXPECT_LT(hidden, plain->clean.face_count() / 2)
        << name << " seed " << seed << ": the garment hides most of the body";
  }
}

INSTANTIATE_TEST_SUITE_P(Garments, GarmentTest,
                         ::testing::Values(GarmentCase{GarmentKind::kSkirt, 2, 1},
                                           GarmentCase{GarmentKind::kRobe, 2, 1},
                                           GarmentCase{GarmentKind::kCape, 1, 1},
                                           GarmentCase{GarmentKind::kSleeves, 4, 2}),
                         [](const auto& param_info) {
                           return std::string(garment_name(param_info.param.kind));
                         });

TEST(Props, AreClosedManifoldsNearTheHand) {
  const StatusOr<Subject> plain = make_subject(mannequin(), small(5));
  ASSERT_TRUE(plain.ok()) << plain.status();
  for (const PropKind kind : {PropKind::kStaff, PropKind::kShield, PropKind::kBag}) {
    const std::string name(prop_name(kind));
    const Dressing d =
        dress_body(mannequin().skeleton, plain->pose, plain->clean, GarmentKind::kNone, kind, 5);
    EXPECT_TRUE(d.garment.positions.empty()) << name << ": a garment nobody asked for";
    const TopologyReport t = analyze_topology(d.prop);
    EXPECT_TRUE(t.closed_manifold()) << name << ": the prop is not a closed manifold";
    EXPECT_TRUE(t.consistently_oriented()) << name;
    EXPECT_EQ(t.genus, 0) << name;
    EXPECT_EQ(d.prop.skin.size(), d.prop.positions.size()) << name << ": unskinned";
  }
}

TEST(DressedSubject, LabelsEveryVertexAndTheTruthSaysWhichIsWhich) {
  SynthSettings st = small(6);
  st.garment = GarmentKind::kRobe;
  st.prop = PropKind::kStaff;
  st.hole_fraction = 0.03;
  st.outlier_fraction = 0.005;
  const StatusOr<Subject> s = make_subject(mannequin(), st);
  ASSERT_TRUE(s.ok()) << s.status();
  for (const TriangleMesh* m : {&s->clean, &s->scan}) {
    const auto labels = face_regions(*m);
    ASSERT_TRUE(labels.ok()) << labels.status();
    ASSERT_TRUE(labels->has_value()) << "a dressed subject's surface carries region labels";
    std::array<int64_t, kSurfaceRegionCount> count{};
    for (const int32_t r : **labels) ++count[r];
    for (int32_t r = 0; r < kSurfaceRegionCount; ++r) {
      EXPECT_GT(count[r], 100) << region_name(r) << " missing from the labelled surface";
    }
  }
  for (int32_t r = 0; r < kSurfaceRegionCount; ++r) {
    EXPECT_GT(s->report.region_area_m2[r], 0.01) << region_name(r) << " has no area";
  }
  const nlohmann::json truth =
      nlohmann::json::parse(truth_to_json(*s, mannequin().skeleton), nullptr, false);
  ASSERT_TRUE(truth.contains("dressing")) << "truth.json names the garment and the prop";
  EXPECT_EQ(truth["dressing"]["garment"], "robe");
  EXPECT_EQ(truth["dressing"]["prop"], "staff");
  EXPECT_EQ(truth["dressing"]["regions"]["garment"]["label"], 1);

  const StatusOr<Subject> again = make_subject(mannequin(), st);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(s->scan.positions, again->scan.positions) << "same seed, other dressed scan";

  const StatusOr<Subject> plain = make_subject(mannequin(), small(6));
  ASSERT_TRUE(plain.ok());
  EXPECT_TRUE(plain->clean.scalars.empty()) << "a plain subject carries no labels";
  EXPECT_EQ(plain->pose.dofs, s->pose.dofs) << "dressing changed the pose";
}

TEST(GarmentNames, ParseAndRejectWithTheChoices) {
  EXPECT_EQ(*parse_garment("cape"), GarmentKind::kCape);
  EXPECT_EQ(*parse_prop("shield"), PropKind::kShield);
  const StatusOr<GarmentKind> bad = parse_garment("kilt");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(std::string(bad.status().message()).find("skirt"), std::string::npos)
      << "the error lists the garments: " << bad.status();
  EXPECT_FALSE(parse_prop("sword").ok()) << "an unknown prop accepted";
}

}  // namespace
}  // namespace scanrig
