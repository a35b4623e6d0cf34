// Synthetic subjects: reproducible to the byte, the requested size, ground truth that
// agrees with the model, and the degradations present when asked for.
#include "synth/synth.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/file_io.h"
#include "mesh/measure.h"
#include "mesh/topology.h"
#include "model/kinematics.h"
#include "model/mannequin.h"
#include "synth/synth_fixture.h"

namespace scanrig {
namespace {

using testing::mannequin;
using testing::small;

std::string file_bytes(const std::filesystem::path& p) {
  return read_file(p.string()).value_or("");
}

TEST(SynthSettings, DefaultsAreValidAndBadValuesNamed) {
  EXPECT_TRUE(SynthSettings{}.validate().ok()) << SynthSettings{}.validate().message();
  SynthSettings s;
  s.target_triangles = 100;
  EXPECT_NE(std::string(s.validate().message()).find("target_triangles"), std::string::npos)
      << s.validate().message();
  s = {};
  s.hole_fraction = 0.9;
  EXPECT_FALSE(s.validate().ok()) << "90 % holes accepted";
  s = {};
  s.noise_mm = std::nan("");
  EXPECT_FALSE(s.validate().ok()) << "NaN noise accepted";
  Template bare = mannequin();
  bare.mesh.skin.clear();
  EXPECT_FALSE(make_subject(bare, small(1)).ok()) << "a template without weights accepted";
}

TEST(Synth, SameSeedSameBytesOtherSeedOtherSubject) {
  SynthSettings st = small(7);
  st.noise_mm = 1;
  st.hole_fraction = 0.05;
  st.outlier_fraction = 0.01;
  st.landmark_noise_mm = 5;
  const auto a = make_subject(mannequin(), st);
  const auto b = make_subject(mannequin(), st);
  ASSERT_TRUE(a.ok() && b.ok()) << a.status().message();
  const auto root = std::filesystem::path(::testing::TempDir()) / "synth_repro";
  ASSERT_TRUE(write_subject(*a, mannequin().skeleton, (root / "a").string()).ok());
  ASSERT_TRUE(write_subject(*b, mannequin().skeleton, (root / "b").string()).ok());
  for (const char* f : {"scan.drc", "scan.ply", "landmarks.json", "landmarks_noisy.json",
                        "truth.json", "truth_clean.ply"}) {
    const std::string x = file_bytes(root / "a" / f), y = file_bytes(root / "b" / f);
    EXPECT_FALSE(x.empty()) << f << " not written";
    EXPECT_EQ(x, y) << f << " differs between two runs with the same seed";
  }
  st.seed = 8;
  const auto c = make_subject(mannequin(), st);
  ASSERT_TRUE(c.ok());
  EXPECT_NE(a->pose.dofs, c->pose.dofs) << "another seed gave the same pose";
  EXPECT_NE(a->clean.positions, c->clean.positions) << "another seed gave the same surface";
}

TEST(Synth, TriangleCountWithinTenPercentOfTheTarget) {
  for (const int64_t target : {10'000, 45'000, 120'000}) {
    SynthSettings st = small(3);
    st.target_triangles = target;
    const auto s = make_subject(mannequin(), st);
    ASSERT_TRUE(s.ok()) << s.status().message();
    EXPECT_NEAR(double(s->clean.face_count()), double(target), 0.1 * target) << "target " << target;
    const TopologyReport r = analyze_topology(s->clean);
    EXPECT_TRUE(r.closed_manifold()) << "clean surface of target " << target << " not closed";
    EXPECT_EQ(r.genus, 0) << "clean surface of target " << target;
  }
}

TEST(Synth, PoseAndLengthsWithinBounds) {
  const Skeleton& sk = mannequin().skeleton;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    SynthSettings st = small(seed);
    const auto s = make_subject(mannequin(), st);
    ASSERT_TRUE(s.ok()) << s.status().message();
    const Status in = check_pose_in_bounds(sk, s->pose);
    EXPECT_TRUE(in.ok()) << "seed " << seed << ": " << in.message();
    for (int g = 0; g < kLengthGroupCount; ++g) {
      const double r = s->pose.lengths_m[g] / sk.length_groups[g].rest_length_m;
      EXPECT_GE(r, 1 - st.length_variation - 1e-12) << length_group_name(g);
      EXPECT_LE(r, 1 + st.length_variation + 1e-12) << length_group_name(g);
    }
  }
}

TEST(Synth, LandmarksAgreeWithTheTruePose) {
  SynthSettings st = small(11);
  st.landmark_noise_mm = 5;
  const auto s = make_subject(mannequin(), st);
  ASSERT_TRUE(s.ok()) << s.status().message();
  const Template& t = mannequin();
  const SkeletonState fk = forward_kinematics(t.skeleton, s->pose);
  // The posed template (no shape, no detail) for surface landmarks.
  const TriangleMesh posed = pose_mesh(t.skeleton, t.mesh, s->pose);
  ASSERT_EQ(s->landmarks.points.size(), t.landmarks.size()) << "a landmark is missing";
  double noise_sum = 0;
  for (const LandmarkDefinition& d : t.landmarks) {
    const Vec3 p = s->landmarks.points.at(d.name);
    switch (d.kind) {
      case LandmarkDefinition::Kind::kJoint:
        EXPECT_LT(distance(p, fk.joint_world[d.index].translation), 1e-12)
            << d.name << " is not the FK joint position of the true pose";
        break;
      case LandmarkDefinition::Kind::kSite: {
        const SiteSpec& site = t.skeleton.sites[d.index];
        EXPECT_LT(distance(p, bone_point(t.skeleton, fk, site.joint, site.rest_position)), 1e-12)
            << d.name;
        break;
      }
      case LandmarkDefinition::Kind::kSurface: {
        const Face& f = t.mesh.faces[d.face];
        const Vec3 q = d.barycentric.x * posed.positions[f[0]] +
                       d.barycentric.y * posed.positions[f[1]] +
                       d.barycentric.z * posed.positions[f[2]];
        // Shape (<= 12 mm on the head: 3 mm), Loop smoothing and detail move it a little.
        EXPECT_LT(distance(p, q), 0.012) << d.name << " far from the posed template's point";
        break;
      }
    }
    noise_sum += squared_norm(s->noisy_landmarks.points.at(d.name) - p);
  }
  const double rms_mm = std::sqrt(noise_sum / (3.0 * t.landmarks.size())) * 1e3;
  EXPECT_GT(rms_mm, 3.0) << "landmark noise too small for sigma 5 mm";
  EXPECT_LT(rms_mm, 7.0) << "landmark noise too large for sigma 5 mm";
}

TEST(Synth, NoiseHolesAndOutliersWhenAsked) {
  SynthSettings st = small(5);
  const auto clean = make_subject(mannequin(), st);
  ASSERT_TRUE(clean.ok());
  const TopologyReport rc = analyze_topology(clean->scan);
  EXPECT_TRUE(rc.closed_manifold()) << "a scan without holes should be closed";
  EXPECT_EQ(clean->scan.positions, clean->clean.positions) << "noise without asking";

  st.noise_mm = 2;
  const auto noisy = make_subject(mannequin(), st);
  ASSERT_TRUE(noisy.ok());
  double sum = 0;
  for (int i = 0; i < noisy->scan.vertex_count(); ++i) {
    sum += squared_norm(noisy->scan.positions[i] - noisy->clean.positions[i]);
  }
  const double rms_mm = std::sqrt(sum / noisy->scan.vertex_count()) * 1e3;
  EXPECT_NEAR(rms_mm, 2.0, 0.15) << "noise RMS should match sigma";
  EXPECT_EQ(noisy->clean.positions, clean->clean.positions) << "noise changed the truth";

  st.noise_mm = 0;
  st.hole_fraction = 0.05;
  const auto holed = make_subject(mannequin(), st);
  ASSERT_TRUE(holed.ok());
  const TopologyReport rh = analyze_topology(holed->scan);
  EXPECT_GT(rh.boundary_loop_count, 2) << "holes requested but the scan is closed";
  const double removed = 1 - surface_area(holed->scan) / surface_area(holed->clean);
  EXPECT_NEAR(removed, 0.05, 0.015) << "removed area fraction";
  // The soles are among the holes: few downward-facing foot vertices survive.
  const auto faces_down = [](const TriangleMesh& m) {
    int n = 0;
    for (int i = 0; i < m.vertex_count(); ++i)
      n += m.normals[i].y < -0.9 && m.positions[i].y < 0.05;
    return n;
  };
  EXPECT_LT(faces_down(holed->scan), faces_down(holed->clean) / 2) << "soles not removed";

  st.hole_fraction = 0;
  st.outlier_fraction = 0.01;
  const auto outl = make_subject(mannequin(), st);
  ASSERT_TRUE(outl.ok());
  const int64_t extra = outl->scan.face_count() - outl->clean.face_count();
  EXPECT_EQ(extra, outl->report.outlier_triangles);
  EXPECT_NEAR(double(extra), 0.01 * outl->clean.vertex_count() / 3, 2.0) << "outlier count";
  EXPECT_EQ(analyze_topology(outl->scan).component_count, 1 + extra)
      << "outliers should float free of the body";
}

}  // namespace
}  // namespace scanrig
