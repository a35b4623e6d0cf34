// The `makehuman` importer on the real CC0 MakeHuman files in ../shared/data/base_model.
#include "model/makehuman_import.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "mesh/topology.h"
#include "model/landmarks.h"
#include "model/template.h"
#include "model/template_io.h"
#include "support/test_data.h"

namespace scanrig {
namespace {

namespace fs = std::filesystem;

const StatusOr<Template>& imported(const fs::path& dir) {
  static const StatusOr<Template> t = import_makehuman((dir / "base_model").string());
  return t;
}

Vec3 landmark(const Template& t, const std::string& name) {
  for (const LandmarkDefinition& d : t.landmarks)
    if (d.name == name) return landmark_rest_position(t, d);
  ADD_FAILURE() << "landmark " << name << " is not defined";
  return {};
}

TEST(MakeHumanTest, ImportsAValidClosedTemplate) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  const auto& r = imported(data);
  ASSERT_TRUE(r.ok()) << r.status();
  const Template& t = *r;
  EXPECT_TRUE(validate_template(t).ok()) << validate_template(t);
  const TopologyReport topo = analyze_topology(t.mesh);
  EXPECT_TRUE(topo.closed_manifold()) << "not a closed manifold";
  EXPECT_EQ(topo.genus, 0) << "genus";
  // 741 proxy vertices + one fan centre per hole (2 eyes, mouth); 730 quads -> 1460 triangles
  // plus the fans (6 + 6 + 12 edges): 744 / 1484; then edge splits (1 vertex, 2 faces each) up
  // to MakeHumanImportSettings::control_vertices.
  const int want = MakeHumanImportSettings{}.control_vertices;
  EXPECT_EQ(t.mesh.vertex_count(), want) << "vertex count";
  EXPECT_EQ(t.mesh.face_count(), 1484 + 2 * (want - 744)) << "face count";
  const UvChartStats uv = uv_chart_stats(t.mesh);
  EXPECT_EQ(uv.chart_count, 1) << "one chart";
  EXPECT_EQ(uv.flipped_triangles, 0) << "no flips";
  EXPECT_EQ(uv.boundary_crossings, 0) << "no overlap";
  // ARAP alone stalls here (mean 5.3, max 20863); the symmetric Dirichlet refinement with its
  // boundary barrier (mesh/pelt_uv.h) must keep these bounds.
  EXPECT_LT(uv.mean_stretch, 1.35) << "pelt too distorted (symmetric Dirichlet gives 1.23)";
  EXPECT_LT(uv.max_stretch, 6.0) << "pelt has a badly stretched triangle (measured 3.83)";
  std::printf("makehuman: %d vertices, %d faces, %zu UVs, stretch mean %.3f max %.3f\n",
              t.mesh.vertex_count(), t.mesh.face_count(), t.mesh.uvs.size(), uv.mean_stretch,
              uv.max_stretch);
}

TEST(MakeHumanTest, TheProxyAsItIsWithoutEdgeSplits) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  MakeHumanImportSettings settings;
  settings.control_vertices = 0;
  const StatusOr<Template> t = import_makehuman((data / "base_model").string(), settings);
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(t->mesh.vertex_count(), 744) << "741 proxy vertices + 3 hole centres";
  EXPECT_EQ(t->mesh.face_count(), 1484) << "730 quads split + the hole fans";
  EXPECT_TRUE(validate_template(*t).ok()) << validate_template(*t);
}

TEST(MakeHumanTest, BodyIsInMetresFeetOnTheFloorAndSymmetric) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  const auto& r = imported(data);
  ASSERT_TRUE(r.ok()) << r.status();
  const Template& t = *r;
  double lo = 1e300, hi = -1e300;
  for (const Vec3& p : t.mesh.positions) lo = std::min(lo, p.y), hi = std::max(hi, p.y);
  EXPECT_NEAR(lo, 0.0, 1e-9) << "feet are not on y = 0";
  EXPECT_NEAR(hi - lo, 1.66, 0.03) << "height of the MakeHuman default body (1.66 m)";
  const auto& j = t.skeleton.joints;
  const std::pair<int, int> pairs[] = {{kLShoulder, kRShoulder},
                                       {kLElbow, kRElbow},
                                       {kLWrist, kRWrist},
                                       {kLHip, kRHip},
                                       {kLKnee, kRKnee},
                                       {kLAnkle, kRAnkle},
                                       {kLSternoclavicular, kRSternoclavicular}};
  for (auto [l, rr] : pairs) {
    const Vec3 a = j[l].rest_position, b = j[rr].rest_position;
    EXPECT_NEAR(a.x, -b.x, 1e-3) << joint_name(l) << " not mirrored";
    EXPECT_NEAR(a.y, b.y, 1e-3) << joint_name(l) << " not mirrored";
    EXPECT_GT(a.x, 0) << joint_name(l) << " is not on the subject's left (+x)";
  }
  // Plausible anatomy: hips below shoulders, knees below hips, ankles below knees.
  EXPECT_GT(j[kLShoulder].rest_position.y, j[kLHip].rest_position.y) << "shoulder below hip";
  EXPECT_GT(j[kLHip].rest_position.y, j[kLKnee].rest_position.y) << "hip below knee";
  EXPECT_GT(j[kLKnee].rest_position.y, j[kLAnkle].rest_position.y) << "knee below ankle";
  EXPECT_GT(j[kSkullbase].rest_position.y, j[kVl1].rest_position.y) << "neck below waist";
}

TEST(MakeHumanTest, SkinWeightsFollowTheBody) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  const auto& r = imported(data);
  ASSERT_TRUE(r.ok()) << r.status();
  const Template& t = *r;
  auto dominant = [&](int32_t v) {
    const SkinInfluences& s = t.mesh.skin[v];
    int best = 0;
    for (int k = 1; k < 4; ++k)
      if (s.weight[k] > s.weight[best]) best = k;
    return s.bone[best];
  };
  // The vertex nearest each site is driven by the site's bone.
  for (const SiteSpec& site : t.skeleton.sites) {
    int32_t best = 0;
    for (int32_t i = 0; i < t.mesh.vertex_count(); ++i)
      if (distance(t.mesh.positions[i], site.rest_position) <
          distance(t.mesh.positions[best], site.rest_position))
        best = i;
    EXPECT_EQ(dominant(best), site.joint) << "site " << site.name << " is weighted elsewhere";
  }
  // Every vertex with x > 0.3 m (outer left arm) is on the left arm chain.
  for (int32_t i = 0; i < t.mesh.vertex_count(); ++i) {
    if (t.mesh.positions[i].x < 0.3) continue;
    const int b = dominant(i);
    EXPECT_TRUE(b == kLShoulder || b == kLElbow || b == kLWrist)
        << "vertex " << i << " of the left arm is driven by " << joint_name(b);
  }
}

TEST(MakeHumanTest, FacialLandmarksSitOnTheFace) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  const auto& r = imported(data);
  ASSERT_TRUE(r.ok()) << r.status();
  const Template& t = *r;
  const Vec3 le = landmark(t, "fdp_3.5"), re = landmark(t, "fdp_3.6");
  EXPECT_GT(le.x, 0) << "the left eye is not on the subject's left";
  EXPECT_NEAR(distance(le, re), 0.063, 0.015) << "interpupillary distance";
  const Vec3 nose = landmark(t, "fdp_9.3");
  EXPECT_GT(nose.z, le.z + 0.01) << "the nose tip is not in front of the eyes";
  EXPECT_LT(nose.y, le.y) << "the nose tip is above the eyes";
  const Vec3 lm = landmark(t, "fdp_8.3"), rm = landmark(t, "fdp_8.4");
  EXPECT_GT(lm.x, rm.x + 0.02) << "mouth corners";
  EXPECT_LT(lm.y, nose.y) << "the mouth is above the nose";
  const Vec3 upper = landmark(t, "fdp_8.1"), lower = landmark(t, "fdp_8.2");
  EXPECT_GT(upper.y, lower.y) << "upper lip below lower lip";
  const Vec3 chin = landmark(t, "fdp_2.1"), boss = landmark(t, "fdp_2.10");
  EXPECT_LT(chin.y, lower.y - 0.02) << "chin bottom not below the lower lip";
  EXPECT_LE(chin.y, boss.y) << "chin bottom above the chin boss";
  const Vec3 hair = landmark(t, "fdp_11.1");
  EXPECT_GT(hair.y, le.y + 0.03) << "hairline not above the eyes";
  EXPECT_GT(landmark(t, "fdp_9.1").x, landmark(t, "fdp_9.2").x) << "nostrils swapped";
  EXPECT_GT(landmark(t, "fdp_3.7").x, landmark(t, "fdp_3.11").x) << "left eye corners swapped";
  EXPECT_GT(landmark(t, "fdp_3.8").x, landmark(t, "fdp_3.12").x) << "right eye corners swapped";
  // Every facial point is on the head, in front.
  const Vec3 skull = t.skeleton.joints[kSkullbase].rest_position;
  for (const LandmarkInfo& info : landmark_vocabulary()) {
    if (info.kind != LandmarkKind::kFacial) continue;
    const Vec3 p = landmark(t, std::string(info.name));
    EXPECT_GT(p.y, skull.y - 0.12) << info.name << " is below the head";
    EXPECT_GT(p.z, skull.z) << info.name << " is behind the skull base";
  }
}

TEST(MakeHumanTest, RoundTripAndLoadByName) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  const auto& r = imported(data);
  ASSERT_TRUE(r.ok()) << r.status();
  const fs::path dir = fs::temp_directory_path() / ("scanrig_mh_" + std::to_string(::getpid()));
  ASSERT_TRUE(write_template(*r, dir.string()).ok()) << write_template(*r, dir.string());
  auto back = read_template(dir.string(), "makehuman");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->mesh.faces, r->mesh.faces) << "faces changed";
  EXPECT_EQ(back->mesh.uv_faces, r->mesh.uv_faces) << "UV faces changed";
  for (int32_t i = 0; i < r->mesh.vertex_count(); ++i)
    ASSERT_LT(distance(back->mesh.positions[i], r->mesh.positions[i]), 1e-6) << "vertex " << i;
  fs::remove_all(dir);
  ::setenv("SCANRIG_MAKEHUMAN_DIR", (data / "base_model").c_str(), 1);
  auto by_env = load_template("makehuman");
  ::unsetenv("SCANRIG_MAKEHUMAN_DIR");
  ASSERT_TRUE(by_env.ok()) << by_env.status();
  EXPECT_EQ(by_env->mesh.vertex_count(), r->mesh.vertex_count()) << "load via the variable";
}

TEST(MakeHumanTest, BadInputsGiveClearErrors) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  auto missing = import_makehuman("/nonexistent/makehuman");
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound) << missing.status();
  // A folder of links to the real files with one file replaced by garbage.
  const fs::path dir = fs::temp_directory_path() / ("scanrig_mh_bad_" + std::to_string(::getpid()));
  const char* files[] = {"base.obj", "proxy741.obj", "proxy741.proxy", "default.mhskel",
                         "default_weights.mhw"};
  for (const char* broken : files) {
    fs::remove_all(dir);
    fs::create_directories(dir);
    for (const char* f : files) {
      if (std::string(f) == broken) {
        std::ofstream(dir / f) << "garbage 1 2 3\n{";
      } else {
        fs::create_symlink(data / "base_model" / f, dir / f);
      }
    }
    auto r = import_makehuman(dir.string());
    ASSERT_FALSE(r.ok()) << "a garbage " << broken << " was accepted";
    EXPECT_NE(std::string(r.status().message()).find("makehuman"), std::string::npos)
        << broken << ": " << r.status();
  }
  fs::remove_all(dir);
  fs::create_directories(dir);
  auto empty = import_makehuman(dir.string());
  ASSERT_FALSE(empty.ok()) << "an empty folder was accepted";
  EXPECT_NE(std::string(empty.status().message()).find("base.obj"), std::string::npos)
      << empty.status();
  fs::remove_all(dir);
}

}  // namespace
}  // namespace scanrig
