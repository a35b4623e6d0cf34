#include "register/medial_surface.h"

#include <gtest/gtest.h>

#include "mesh/primitives.h"
#include "model/kinematics.h"
#include "model/mannequin.h"
#include "register/register.h"
#include "register/register_support.h"

namespace scanrig {
namespace {

std::string message(const Status& s) { return std::string(s.message()); }

TEST(MedialSurfaceTest, SlabThinsToItsMidPlane) {
  // A 40 x 30 x 8 cm box: its medial surface is (mostly) the mid-plane z = 0.
  TriangleMesh box = cube(1.0);
  for (Vec3& p : box.positions) p = {p.x * 0.4, p.y * 0.3, p.z * 0.08};
  const auto m = compute_medial_surface(&box, nullptr);
  ASSERT_TRUE(m.ok()) << message(m.status());
  ASSERT_GT(m->voxel_centres.size(), 100u) << "a slab's medial surface is a sheet";
  int near_mid = 0;
  for (const Vec3& c : m->voxel_centres) near_mid += std::abs(c.z) <= 0.011 ? 1 : 0;
  EXPECT_GT(near_mid, 0.8 * m->voxel_centres.size()) << "medial voxels off the mid-plane";
  EXPECT_LT(m->voxel_centres.size(), static_cast<size_t>(m->solid_voxel_count) / 3)
      << "thinning removed too little";
  // A ray through the slab from the front meets the mid-plane.
  const auto hit = closest_point_on_ray(*m, {{0.05, 0.02, 1.0}, {0, 0, -1}});
  ASSERT_TRUE(hit.ok()) << message(hit.status());
  EXPECT_LT(std::abs(hit->point.z), 0.012) << "ray resolved off the mid-plane";
  EXPECT_LT(hit->distance_m, 0.01) << "the ray passes through the medial sheet";
}

TEST(MedialSurfaceTest, PointCloudIsClosedBeforeThinning) {
  // Samples of a sphere with a 4 cm hole: closing seals it, the medial set sits near the centre.
  const TriangleMesh sphere = icosphere(4, 0.12);
  PointCloud cloud;
  for (const Vec3& p : sphere.positions) {
    if (p.y > 0.115) continue;  // the hole
    cloud.positions.push_back(p);
  }
  const auto m = compute_medial_surface(nullptr, &cloud);
  ASSERT_TRUE(m.ok()) << message(m.status());
  EXPECT_GT(m->solid_voxel_count, 4000) << "the sphere must be filled, not a shell";
  const auto hit = closest_point_on_ray(*m, {{0.5, 0.0, 0.0}, {-1, 0, 0}});
  ASSERT_TRUE(hit.ok()) << message(hit.status());
  EXPECT_LT(norm(hit->point), 0.03) << "ray through a ball resolves near its centre";
}

TEST(MedialSurfaceTest, EmptyScanIsAnError) {
  const TriangleMesh empty;
  EXPECT_EQ(compute_medial_surface(&empty, nullptr).status().code(),
            absl::StatusCode::kFailedPrecondition)
      << "an empty scan must be refused";
}

// Rays clicked from the front at joints of a mannequin scan (its A-pose, re-proportioned and
// moved) resolve near the joints, and registration from them works; a ray that misses the body
// is an error naming the landmark. Trunk joints lie off the medial surface (the paper's point in
// 3.2: the medial surface only guides), so vl1 gets a looser bound than the limb joints.
TEST(MedialSurfaceTest, RayLandmarksOnAMannequinScan) {
  const Template t = make_mannequin();
  testing::Subject subject;
  subject.truth = Pose::rest(t.skeleton);
  subject.truth.lengths_m[kThigh] *= 1.08;
  subject.truth.lengths_m[kForearm] *= 0.93;
  subject.truth.root_translation = {0.3, 0.05, -0.2};
  for (const LandmarkDefinition& d : t.landmarks) {
    subject.landmarks.points[d.name] = landmark_model_position(t, d, subject.truth);
  }
  const TriangleMesh scan = pose_mesh(t.skeleton, t.mesh, subject.truth);
  LandmarkSet set = subject.landmarks;
  const Vec3 forward{0, 0, 1};
  for (const char* name : {"l_knee", "r_knee", "l_elbow", "r_elbow", "l_ankle", "vl1"}) {
    const Vec3 p = set.points.at(name);
    set.points.erase(name);
    set.rays[name] = {p + 2.0 * forward, -1.0 * forward};
  }
  const auto r = register_to_landmarks(t, set, {.mesh = &scan});
  ASSERT_TRUE(r.ok()) << message(r.status());
  EXPECT_GT(r->report.medial_voxel_count, 0) << "medial surface computed";
  for (const LandmarkResidual& lr : r->report.landmarks) {
    if (!lr.from_ray) continue;
    const double err = distance(lr.target, subject.landmarks.points.at(lr.name));
    EXPECT_LT(err, lr.name == "vl1" ? 0.06 : 0.03)
        << lr.name << " resolved " << err * 1000 << " mm from the true joint";
    std::printf("ray %s resolved %.1f mm from the joint\n", lr.name.c_str(), err * 1000);
  }
  set.rays["l_elbow"] = {set.rays["l_elbow"].origin + Vec3{0, 3, 0}, set.rays["l_elbow"].direction};
  const auto bad = register_to_landmarks(t, set, {.mesh = &scan});
  ASSERT_FALSE(bad.ok()) << "a ray above the subject's head was accepted";
  EXPECT_NE(message(bad.status()).find("ray landmark l_elbow passes"), std::string::npos)
      << message(bad.status());
}

}  // namespace
}  // namespace scanrig
