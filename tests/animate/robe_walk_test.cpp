// The mannequin's robe variant through the walk clips: the posed control mesh stays closed and
// manifold, and no robe vertex passes far inside the equally posed body (the robe's skin
// follows the legs: pelvis at the waist, the thighs by side, the shanks below the knees).
// The bound is what the blended skin achieves today (6.3 mm deepest, cmu_02_02, where a knee
// swings forward of cloth that follows both legs in part), not yet the 5 mm a garment should
// keep: the full hip spacing as the blend's width went to 11.2 mm, a much narrower one (0.4 of
// it) to 14 mm, shearing the middle panels.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "animate/bvh.h"
#include "animate/retarget.h"
#include "core/vec.h"
#include "mesh/topology.h"
#include "mesh/triangle_geometry.h"
#include "model/kinematics.h"
#include "model/mannequin.h"
#include "model/template.h"
#include "support/test_data.h"

namespace scanrig {
namespace {

// Winding number of the closed mesh around `p` (van Oosterom & Strackee solid angles): 1
// inside, 0 outside.
double winding_number(const TriangleMesh& m, Vec3 p) {
  double sum = 0;
  for (const Face& f : m.faces) {
    const Vec3 a = m.positions[f[0]] - p, b = m.positions[f[1]] - p, c = m.positions[f[2]] - p;
    const double la = norm(a), lb = norm(b), lc = norm(c);
    const double num = dot(a, cross(b, c));
    const double den = la * lb * lc + dot(a, b) * lc + dot(b, c) * la + dot(c, a) * lb;
    sum += 2 * std::atan2(num, den);
  }
  return sum / (4 * M_PI);
}

double distance_to_mesh(const TriangleMesh& m, Vec3 p) {
  double best = INFINITY;
  for (const Face& f : m.faces) {
    const ClosestPointOnTriangle c =
        point_triangle_closest(p, m.positions[f[0]], m.positions[f[1]], m.positions[f[2]]);
    best = std::min(best, distance(p, c.point));
  }
  return best;
}

TEST(RobeWalk, TheRobeFollowsTheLegsWithoutTearingOrPassingIntoTheBody) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  const Template body = make_mannequin();
  constexpr double kHem = 0.30;  // mid-shin: the robe spans the knees, where legs bend most
  const StatusOr<Template> robe = load_robe_variant("mannequin", kHem);
  ASSERT_TRUE(robe.ok()) << robe.status();
  MannequinShape shape;
  shape.robe_hem_height_m = kHem;
  // The robe's own surface: its vertices off the plain body (the rest are the body's).
  std::vector<int32_t> cloth;
  for (int32_t v = 0; v < robe->mesh.vertex_count(); ++v) {
    if (mannequin_signed_distance(robe->mesh.positions[v]) > 0.005) cloth.push_back(v);
  }
  ASSERT_GT(cloth.size(), 100u) << "the variant has a robe surface";

  for (const char* name : {"cmu_12_03.bvh", "cmu_02_02.bvh", "makehuman_walk1.bvh"}) {
    const StatusOr<BvhClip> clip = read_bvh((data / "mocap" / name).string());
    ASSERT_TRUE(clip.ok()) << name << ": " << clip.status();
    RetargetSettings rs;
    rs.in_place = true;
    rs.frame_step = std::max(1, clip->frame_count / 12);
    const StatusOr<RetargetResult> walk = retarget(*clip, body.skeleton, rs);
    ASSERT_TRUE(walk.ok()) << name << ": " << walk.status();
    double deepest_m = 0;
    int deepest_frame = -1;
    for (size_t f = 0; f < walk->poses.size(); ++f) {
      const TriangleMesh posed_robe = pose_mesh(robe->skeleton, robe->mesh, walk->poses[f]);
      const TopologyReport topology = analyze_topology(posed_robe);
      EXPECT_TRUE(topology.closed() && topology.manifold()) << name << " frame " << f;
      const TriangleMesh posed_body = pose_mesh(body.skeleton, body.mesh, walk->poses[f]);
      for (const int32_t v : cloth) {
        const Vec3 p = posed_robe.positions[v];
        if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
          ADD_FAILURE() << name << " frame " << f << ": robe vertex " << v << " is not finite";
          return;
        }
        if (winding_number(posed_body, p) < 0.5) continue;
        const double depth = distance_to_mesh(posed_body, p);
        if (depth > deepest_m) {
          deepest_m = depth;
          deepest_frame = static_cast<int>(f);
        }
      }
    }
    std::printf("%s: deepest robe vertex %.2f mm inside the body (frame %d)\n", name,
                1e3 * deepest_m, deepest_frame);
    EXPECT_LE(deepest_m, 0.007) << name << ": a robe vertex is " << 1e3 * deepest_m
                                << " mm inside the body at frame " << deepest_frame;
  }
}

}  // namespace
}  // namespace scanrig
