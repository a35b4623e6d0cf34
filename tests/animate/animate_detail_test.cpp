#include "animate/animate_detail.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>

#include "animate/retarget.h"
#include "animate/test_pelt.h"
#include "map/control_surface.h"
#include "mesh/topology.h"
#include "model/mannequin.h"
#include "support/test_data.h"

namespace scanrig {
namespace {

// A smooth synthetic detail map over the chart: a few millimetres of ripples.
DisplacementImage synthetic_map(int size) {
  DisplacementImage im;
  im.width = im.height = size;
  im.d_m.resize(size_t(size) * size);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const double u = (x + 0.5) / size, v = 1 - (y + 0.5) / size;
      im.at(x, y) = float(0.002 + 0.003 * std::sin(2 * M_PI * 5 * u) * std::cos(2 * M_PI * 4 * v));
    }
  return im;
}

// Vertices of a reconstructed mesh that sit on a chart seam (several UV corners): their d is
// the mean of the map at their chart positions, by construction of reconstruct_level.
std::vector<bool> seam_vertices(const TriangleMesh& m) {
  std::vector<int> first_uv(m.positions.size(), -1);
  std::vector<bool> seam(m.positions.size(), false);
  for (size_t f = 0; f < m.faces.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int v = m.faces[f][k], t = m.uv_faces[f][k];
      if (first_uv[v] < 0) first_uv[v] = t;
      if (m.uvs[first_uv[v]] != m.uvs[t]) seam[v] = true;
    }
  return seam;
}

struct FrameCheck {
  double max_displacement_error_m = 0;  // |d along nc - map(u)| over non-seam vertices
  double max_off_normal_m = 0;          // distance of p - pc from the line along nc
  bool closed = true;
};

FrameCheck check_frame(const AnimatedFrame& frame, const ReconstructedMesh& rest,
                       const DisplacementImage& original, const std::vector<bool>& seam) {
  FrameCheck c;
  const TopologyReport topo = analyze_topology(frame.detail);
  c.closed = topo.closed_manifold();
  const auto normals = control_vertex_normals(frame.control);
  EXPECT_TRUE(normals.ok()) << normals.status();
  for (size_t i = 0; i < rest.binding.size(); ++i) {
    const NormalVolumeCoordinates& b = rest.binding[i];
    Vec3 pc, nc;
    control_point_and_normal(frame.control, *normals, b.face, b.a, b.b, &pc, &nc);
    const Vec3 offset = frame.detail.positions[i] - pc;
    const double d = dot(offset, nc) / squared_norm(nc);
    c.max_off_normal_m = std::max(c.max_off_normal_m, norm(offset - d * nc));
    if (seam[i]) continue;
    const double expected = sample_bilinear(original, chart_point(frame.control, b.face, b.a, b.b));
    c.max_displacement_error_m = std::max(c.max_displacement_error_m, std::abs(d - expected));
  }
  return c;
}

class AnimateDetail : public ::testing::Test {
 protected:
  void SetUp() override {
    tmpl_ = make_mannequin();
    if (!tmpl_.mesh.has_uvs()) {
      // A template without its chart yet: give it one.
      const Status pelt = testing::add_humanoid_pelt(&tmpl_.mesh);
      ASSERT_TRUE(pelt.ok()) << pelt;
    }
    original_ = synthetic_map(256);
    quantised_ = original_;
    // As stored in the result's 16-bit PNG: quantise and restore.
    const std::vector<uint16_t> codes = quantise(quantised_);
    dequantise(quantised_, codes);
    ASSERT_GT(quantised_.quantisation_error_m, 0) << "the map must not be constant";
  }
  Template tmpl_;
  DisplacementImage original_, quantised_;
};

TEST_F(AnimateDetail, RestPoseReproducesTheMapAndRejectsAMeshWithoutSkin) {
  auto anim = DetailAnimator::create(tmpl_.mesh, tmpl_.skeleton, quantised_, 1);
  ASSERT_TRUE(anim.ok()) << anim.status();
  auto frame = anim->pose(Pose::rest(tmpl_.skeleton));
  ASSERT_TRUE(frame.ok()) << frame.status();
  const FrameCheck c =
      check_frame(*frame, anim->rest(), original_, seam_vertices(anim->rest().mesh));
  EXPECT_TRUE(c.closed) << "the rest-pose detail surface must be closed";
  EXPECT_LE(c.max_displacement_error_m, quantised_.quantisation_error_m + 1e-7)
      << "rest pose: displacement along the normal vs the map";

  TriangleMesh no_skin = tmpl_.mesh;
  no_skin.skin.clear();
  const auto refused = DetailAnimator::create(no_skin, tmpl_.skeleton, quantised_, 1);
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kFailedPrecondition) << refused.status();
  Pose bad = Pose::rest(tmpl_.skeleton);
  bad.dofs.pop_back();
  EXPECT_FALSE(anim->pose(bad).ok()) << "a pose with the wrong DOF count";
  bad = Pose::rest(tmpl_.skeleton);
  bad.dofs[0] = 100.0;
  EXPECT_FALSE(anim->pose(bad).ok()) << "a pose outside the bounds";
}

// Acceptance of animation: over a walk clip, every frame's surface is closed where the control
// mesh is, and each vertex's displacement along the (posed) normal equals the map's value
// within the quantisation error.
TEST_F(AnimateDetail, WalkClipKeepsSurfaceClosedAndDetailAlongTheNormal) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  ASSERT_TRUE(analyze_topology(tmpl_.mesh).closed_manifold()) << "the control mesh is closed";
  const auto clip = read_bvh((data / "mocap" / "cmu_12_03.bvh").string());
  ASSERT_TRUE(clip.ok()) << clip.status();
  RetargetSettings rs;
  rs.frame_step = 8;  // 120 Hz -> 15 Hz: 71 frames
  const auto motion = retarget(*clip, tmpl_.skeleton, rs);
  ASSERT_TRUE(motion.ok()) << motion.status();
  auto anim = DetailAnimator::create(tmpl_.mesh, tmpl_.skeleton, quantised_, 2);
  ASSERT_TRUE(anim.ok()) << anim.status();
  const std::vector<bool> seam = seam_vertices(anim->rest().mesh);
  double worst_d = 0, worst_off = 0, max_motion = 0;
  for (size_t f = 0; f < motion->poses.size(); ++f) {
    auto frame = anim->pose(motion->poses[f]);
    ASSERT_TRUE(frame.ok()) << "frame " << f << ": " << frame.status();
    const FrameCheck c = check_frame(*frame, anim->rest(), original_, seam);
    EXPECT_TRUE(c.closed) << "frame " << f << ": the detail surface is not closed";
    worst_d = std::max(worst_d, c.max_displacement_error_m);
    worst_off = std::max(worst_off, c.max_off_normal_m);
    for (size_t i = 0; i < frame->detail.positions.size(); i += 97) {
      max_motion = std::max(max_motion,
                            distance(frame->detail.positions[i], anim->rest().mesh.positions[i]));
    }
  }
  std::printf(
      "walk: %zu frames, level 2 (%d vertices), max |d - map| = %.3g m, e = %.3g m, "
      "max off-normal = %.3g m\n",
      motion->poses.size(), anim->rest().mesh.vertex_count(), worst_d,
      quantised_.quantisation_error_m, worst_off);
  EXPECT_LE(worst_d, quantised_.quantisation_error_m + 1e-7)
      << "displacement along the posed normal vs the map, over the walk";
  EXPECT_LT(worst_off, 1e-9) << "the detail must sit on the posed normal line";
  EXPECT_GT(max_motion, 0.2) << "the walk must actually move the surface (m)";
}

}  // namespace
}  // namespace scanrig
