// Invariants of the generated `mannequin` template: topology, size, triangle shape,
// symmetry, skin weights, skeleton and landmark definitions.
#include "model/mannequin.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>

#include "mesh/measure.h"
#include "mesh/pelt_uv.h"
#include "mesh/topology.h"
#include "mesh/triangle_geometry.h"
#include "mesh/validate.h"
#include "model/landmarks.h"
#include "model/skeleton.h"

namespace scanrig {
namespace {

constexpr double kPi = 3.14159265358979323846;

const Template& mannequin() {
  static const Template t = make_mannequin();
  return t;
}

Vec3 mirror(Vec3 p) { return {-p.x, p.y, p.z}; }

double distance_to_mesh(const TriangleMesh& m, Vec3 p) {
  double best = 1e300;
  for (const Face& f : m.faces) {
    best = std::min(
        best, point_triangle_closest(p, m.positions[f[0]], m.positions[f[1]], m.positions[f[2]])
                  .squared_distance);
  }
  return std::sqrt(best);
}

Vec3 rest_position(const Template& t, const LandmarkDefinition& d) {
  switch (d.kind) {
    case LandmarkDefinition::Kind::kJoint:
      return t.skeleton.joints[d.index].rest_position;
    case LandmarkDefinition::Kind::kSite:
      return t.skeleton.sites[d.index].rest_position;
    case LandmarkDefinition::Kind::kSurface:
      break;
  }
  const Face& f = t.mesh.faces[d.face];
  return d.barycentric.x * t.mesh.positions[f[0]] + d.barycentric.y * t.mesh.positions[f[1]] +
         d.barycentric.z * t.mesh.positions[f[2]];
}

TEST(Mannequin, IsAClosedGenusZeroManifoldInOnePiece) {
  const TriangleMesh& m = mannequin().mesh;
  ASSERT_TRUE(validate_mesh(m).ok()) << validate_mesh(m).message();
  const TopologyReport r = analyze_topology(m);
  EXPECT_TRUE(r.closed()) << r.boundary_edge_count << " boundary edges";
  EXPECT_TRUE(r.edge_manifold()) << r.non_manifold_edge_count << " non-manifold edges";
  EXPECT_TRUE(r.vertex_manifold()) << r.non_manifold_vertex_count << " bowtie vertices";
  EXPECT_TRUE(r.consistently_oriented())
      << r.inconsistent_orientation_edge_count << " edges with flipped neighbours";
  EXPECT_EQ(r.component_count, 1) << "the mannequin must be a single piece";
  EXPECT_EQ(r.isolated_vertex_count, 0) << "unused vertices";
  EXPECT_EQ(r.euler_characteristic, 2) << "V - E + F of a sphere";
  EXPECT_EQ(r.genus, 0) << "handles in the body";
}

TEST(Mannequin, SizeIsAControlMesh) {
  const TriangleMesh& m = mannequin().mesh;
  EXPECT_GE(m.vertex_count(), 1000) << "too coarse for a control mesh";
  EXPECT_LE(m.vertex_count(), 1500) << "too fine for a control mesh";
  EXPECT_EQ(m.face_count(), 2 * m.vertex_count() - 4) << "a closed genus-0 triangle mesh";
  ASSERT_EQ(m.normals.size(), m.positions.size()) << "normals missing";
  for (const Vec3& n : m.normals) ASSERT_NEAR(norm(n), 1.0, 1e-9) << "normal not unit";
}

TEST(Mannequin, HasOnePeltChartWithoutFlips) {
  const Template& t = mannequin();
  ASSERT_TRUE(t.mesh.has_uvs()) << "the mannequin has no UV chart";
  const UvChartStats st = uv_chart_stats(t.mesh);
  EXPECT_EQ(st.chart_count, 1) << "the pelt must be a single chart";
  EXPECT_EQ(st.flipped_triangles, 0) << "flipped UV triangles";
  EXPECT_EQ(st.boundary_crossings, 0) << "the chart overlaps itself";
  const Status v = validate_template(t);
  EXPECT_TRUE(v.ok()) << v.message();
}

TEST(Mannequin, OutwardOrientationAndOnTheImplicitSurface) {
  const TriangleMesh& m = mannequin().mesh;
  // Signed volume > 0 for counter-clockwise faces seen from outside.
  double volume = 0;
  for (const Face& f : m.faces) {
    volume += dot(m.positions[f[0]], cross(m.positions[f[1]], m.positions[f[2]])) / 6.0;
  }
  EXPECT_GT(volume, 0.04) << "faces point inwards, or the body is too thin (m^3)";
  EXPECT_LT(volume, 0.11) << "body volume (m^3) implausible for a 1.75 m adult";
  for (int i = 0; i < m.vertex_count(); ++i) {
    ASSERT_LT(std::abs(mannequin_signed_distance(m.positions[i])), 1e-4)
        << "vertex " << i << " is off the implicit body";
  }
}

TEST(Mannequin, HumanProportionsInTheStandardFrame) {
  const Template& t = mannequin();
  const Bounds b = compute_bounds(t.mesh);
  EXPECT_NEAR(b.min.y, 0.0, 0.005) << "feet on the floor";
  EXPECT_NEAR(b.max.y, 1.75, 0.01) << "height";
  EXPECT_NEAR(b.max.x, -b.min.x, 0.005) << "arm span not centred";
  EXPECT_GT(b.max.x, 0.7) << "arms should reach out in an A-pose";
  EXPECT_LT(b.max.x, 0.85) << "arms too long or too high";
  // The face looks along +Z: the nose tip is the head's frontmost point.
  const auto& J = t.skeleton.joints;
  const Vec3 arm = normalized(J[kLWrist].rest_position - J[kLShoulder].rest_position);
  EXPECT_GT(arm.x, 0) << "subject's left arm must be at +X";
  const double down_deg = std::asin(-arm.y) * 180 / kPi;
  EXPECT_GE(down_deg, 35) << "A-pose: arms 40-45 degrees below horizontal";
  EXPECT_LE(down_deg, 50) << "A-pose: arms 40-45 degrees below horizontal";
  double front_z = -1;
  for (const Vec3& p : t.mesh.positions) {
    if (p.y > 1.5) front_z = std::max(front_z, p.z);
  }
  for (const LandmarkDefinition& d : t.landmarks) {
    if (d.name == "fdp_9.3") {
      EXPECT_NEAR(rest_position(t, d).z, front_z, 0.01) << "nose tip is not the frontmost point";
    }
  }
}

TEST(Mannequin, TrianglesAreWellShaped) {
  const TriangleMesh& m = mannequin().mesh;
  double min_angle = kPi;
  int below_20 = 0;
  for (const Face& f : m.faces) {
    for (int k = 0; k < 3; ++k) {
      const Vec3 a = m.positions[f[k]], b = m.positions[f[(k + 1) % 3]],
                 c = m.positions[f[(k + 2) % 3]];
      const double ang = std::acos(std::clamp(dot(normalized(b - a), normalized(c - a)), -1., 1.));
      min_angle = std::min(min_angle, ang);
      if (ang < 20 * kPi / 180) ++below_20;
    }
  }
  EXPECT_GT(min_angle * 180 / kPi, 12.0) << "a sliver triangle in the template";
  EXPECT_LT(below_20, m.face_count() / 100) << "more than 1 % of corners below 20 degrees";
}

TEST(Mannequin, MirrorImageCoincidesWithTheMesh) {
  const TriangleMesh& m = mannequin().mesh;
  // The surface is symmetric by construction; the mesh is symmetric up to its resolution.
  double worst = 0, sum = 0;
  int n = 0;
  for (int i = 0; i < m.vertex_count(); i += 3) {
    const double d = distance_to_mesh(m, mirror(m.positions[i]));
    worst = std::max(worst, d);
    sum += d;
    ++n;
  }
  EXPECT_LT(sum / n, 0.003) << "left and right sides differ on average by more than 3 mm";
  EXPECT_LT(worst, 0.015) << "left and right sides differ somewhere by more than 15 mm";
  const Skeleton& s = mannequin().skeleton;
  const std::pair<int, int> pairs[] = {{kLSternoclavicular, kRSternoclavicular},
                                       {kLShoulder, kRShoulder},
                                       {kLElbow, kRElbow},
                                       {kLWrist, kRWrist},
                                       {kLHip, kRHip},
                                       {kLKnee, kRKnee},
                                       {kLAnkle, kRAnkle}};
  for (const auto& [l, r] : pairs) {
    EXPECT_LT(distance(mirror(s.joints[l].rest_position), s.joints[r].rest_position), 1e-12)
        << joint_name(l) << " is not the mirror of " << joint_name(r);
    ASSERT_EQ(s.joints[l].dofs.size(), s.joints[r].dofs.size());
    for (size_t k = 0; k < s.joints[l].dofs.size(); ++k) {
      const Vec3 a = s.joints[l].dofs[k].axis, b = s.joints[r].dofs[k].axis;
      // A rotation axis mirrors as (x, -y, -z) so the same angle is the mirrored motion.
      EXPECT_LT(distance(Vec3{a.x, -a.y, -a.z}, b), 1e-12) << s.joints[r].dofs[k].name;
      EXPECT_EQ(s.joints[l].dofs[k].lower_rad, s.joints[r].dofs[k].lower_rad);
      EXPECT_EQ(s.joints[l].dofs[k].upper_rad, s.joints[r].dofs[k].upper_rad);
    }
  }
}

TEST(Mannequin, SkinWeightsAreValidAndSmooth) {
  const TriangleMesh& m = mannequin().mesh;
  ASSERT_EQ(m.skin.size(), m.positions.size()) << "every vertex needs skin weights";
  std::set<int> used;
  for (int i = 0; i < m.vertex_count(); ++i) {
    double sum = 0;
    for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
      ASSERT_GE(m.skin[i].weight[k], 0.0) << "negative weight at vertex " << i;
      ASSERT_GE(m.skin[i].bone[k], 0);
      ASSERT_LT(m.skin[i].bone[k], kJointCount);
      sum += m.skin[i].weight[k];
      if (m.skin[i].weight[k] > 0.5) used.insert(m.skin[i].bone[k]);
    }
    ASSERT_NEAR(sum, 1.0, 1e-12) << "weights of vertex " << i << " do not sum to 1";
  }
  EXPECT_EQ(used.size(), static_cast<size_t>(kJointCount)) << "a bone dominates no vertex";
  // Smooth: across any edge the weights change by little (total variation of the vector).
  const auto dense = [&](int i) {
    std::array<double, kJointCount> w{};
    for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
      w[m.skin[i].bone[k]] += m.skin[i].weight[k];
    }
    return w;
  };
  double worst = 0;
  for (const Edge& e : unique_edges(m)) {
    const auto a = dense(e[0]), b = dense(e[1]);
    double tv = 0;
    for (int j = 0; j < kJointCount; ++j) tv += std::abs(a[j] - b[j]);
    worst = std::max(worst, tv);
  }
  EXPECT_LT(worst, 0.8) << "weights jump across an edge";
  // Hands move with the wrists, feet with the ankles.
  const Template& t = mannequin();
  for (const SiteSpec& site : t.skeleton.sites) {
    int nearest = 0;
    for (int i = 0; i < m.vertex_count(); ++i) {
      if (distance(m.positions[i], site.rest_position) <
          distance(m.positions[nearest], site.rest_position)) {
        nearest = i;
      }
    }
    EXPECT_EQ(m.skin[nearest].bone[0], site.joint) << site.name << " not carried by its bone";
    EXPECT_GT(m.skin[nearest].weight[0], 0.95) << site.name << " not carried by its bone";
  }
}

TEST(Mannequin, SkeletonIsValidWithRoomForSynthesis) {
  const Skeleton& s = mannequin().skeleton;
  const Status st = validate_skeleton(s);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_EQ(s.dof_count(), 35) << "the paper's 35 rotational DOFs";
  for (int g = 0; g < kLengthGroupCount; ++g) {
    const LengthGroupSpec& l = s.length_groups[g];
    EXPECT_LE(l.lower_m, 0.8 * l.rest_length_m) << length_group_name(g) << ": bound too tight";
    EXPECT_GE(l.upper_m, 1.2 * l.rest_length_m) << length_group_name(g) << ": bound too tight";
  }
  for (int j = 0; j < kJointCount; ++j) {
    EXPECT_LT(mannequin_signed_distance(s.joints[j].rest_position), -0.01)
        << joint_name(j) << " is not inside the body";
  }
  // Knee and elbow flexion are one-sided, as anatomy is.
  EXPECT_EQ(s.joints[kLKnee].dofs[0].lower_rad, 0.0) << "knee hyperextension";
  EXPECT_NEAR(s.joints[kLElbow].dofs[0].upper_rad, 150 * kPi / 180, 1e-9);
}

TEST(Mannequin, EveryVocabularyLandmarkIsDefinedWhereItBelongs) {
  const Template& t = mannequin();
  std::set<std::string> defined;
  for (const LandmarkDefinition& d : t.landmarks) {
    EXPECT_TRUE(defined.insert(d.name).second) << d.name << " defined twice";
    ASSERT_TRUE(find_landmark(d.name).has_value()) << d.name << " is not in the vocabulary";
    const Vec3 p = rest_position(t, d);
    const double sd = mannequin_signed_distance(p);
    switch (find_landmark(d.name)->kind) {
      case LandmarkKind::kJoint:
        EXPECT_EQ(d.kind, LandmarkDefinition::Kind::kJoint) << d.name;
        EXPECT_LT(sd, -0.01) << d.name << " is not inside the body";
        break;
      case LandmarkKind::kExtremity:
        EXPECT_EQ(d.kind, LandmarkDefinition::Kind::kSite) << d.name;
        EXPECT_LT(distance_to_mesh(t.mesh, p), 1e-6) << d.name << " is not on the surface";
        break;
      case LandmarkKind::kFacial:
        ASSERT_EQ(d.kind, LandmarkDefinition::Kind::kSurface) << d.name;
        ASSERT_GE(d.face, 0);
        ASSERT_LT(d.face, t.mesh.face_count());
        EXPECT_NEAR(d.barycentric.x + d.barycentric.y + d.barycentric.z, 1.0, 1e-9) << d.name;
        EXPECT_GE(std::min({d.barycentric.x, d.barycentric.y, d.barycentric.z}), 0.0) << d.name;
        EXPECT_LT(std::abs(sd), 0.005) << d.name << " is not on the implicit surface";
        EXPECT_GT(p.y, 1.5) << d.name << " is not on the head";
        EXPECT_GT(p.z, 0.05) << d.name << " is not on the face";
        break;
    }
  }
  for (const LandmarkInfo& info : landmark_vocabulary()) {
    EXPECT_TRUE(defined.count(std::string(info.name))) << info.name << " has no definition";
  }
  // Left is the subject's left (+X); the eye sockets are hollow, the nose sticks out.
  std::map<std::string, Vec3> p;
  for (const LandmarkDefinition& d : t.landmarks) p[d.name] = rest_position(t, d);
  EXPECT_GT(p["fdp_3.5"].x, 0.02) << "left pupil not at +X";
  EXPECT_LT(p["fdp_3.6"].x, -0.02) << "right pupil not at -X";
  EXPECT_GT(p["fdp_8.3"].x, p["fdp_8.4"].x) << "mouth corners swapped";
  EXPECT_GT(p["fdp_9.3"].z, p["fdp_3.5"].z + 0.025) << "nose does not stand out of the face";
  double brow_z = -1;  // the brow above the left pupil
  for (const Vec3& v : t.mesh.positions) {
    if (std::abs(v.x - p["fdp_3.5"].x) < 0.012 && std::abs(v.y - 1.685) < 0.012) {
      brow_z = std::max(brow_z, v.z);
    }
  }
  EXPECT_LT(p["fdp_3.5"].z, brow_z - 0.006) << "the eye socket is not hollow";
  EXPECT_LT(p["fdp_2.1"].y, p["fdp_8.2"].y) << "chin above the mouth";
  EXPECT_GT(p["l_hand_tip"].x, p["l_wrist"].x + 0.13) << "hand tip too near the wrist";
  EXPECT_GT(p["l_toe_tip"].z, 0.15) << "toes should point forward";
}

// The robe variant: a valid template whose surface closes the gap between the legs down to the
// hem, on its own implicit surface, skinned so that the cloth between the legs follows both.
TEST(MannequinRobe, CoversTheGapBetweenTheLegsAndBlendsBothLegs) {
  MannequinShape shape;
  shape.robe_hem_height_m = 0.30;
  const StatusOr<Template> robe = make_mannequin_variant(shape);
  ASSERT_TRUE(robe.ok()) << robe.status();
  const Status valid = validate_template(*robe);
  EXPECT_TRUE(valid.ok()) << valid;  // closed, manifold, genus 0, one UV chart, landmarks
  EXPECT_EQ(robe->name, "mannequin_robe");
  EXPECT_EQ(robe->landmarks.size(), mannequin().landmarks.size()) << "the same vocabulary";
  for (int j = 0; j < kJointCount; ++j) {
    EXPECT_EQ(robe->skeleton.joints[j].rest_position, mannequin().skeleton.joints[j].rest_position)
        << "the same skeleton";
  }
  double worst = 0;
  for (const Vec3& p : robe->mesh.positions) {
    worst = std::max(worst, std::abs(mannequin_signed_distance(p, shape)));
  }
  EXPECT_LT(worst, 1e-4) << "the variant lies on its implicit surface (m)";
  // Between the knees: inside the robe, outside the plain body.
  const Vec3 between_knees{0, 0.45, 0};
  EXPECT_LT(mannequin_signed_distance(between_knees, shape), -0.01);
  EXPECT_GT(mannequin_signed_distance(between_knees), 0.02);
  EXPECT_GT(mannequin_signed_distance({0, 0.25, 0}, shape), 0) << "below the hem the legs part";
  // Cloth in the middle of the front follows both legs; cloth over a knee follows its leg.
  int blended = 0, middle = 0;
  for (int32_t v = 0; v < robe->mesh.vertex_count(); ++v) {
    const Vec3 p = robe->mesh.positions[v];
    if (mannequin_signed_distance(p) < 0.01 || p.y > 0.7 || p.y < 0.35) continue;
    double left = 0, right = 0;
    const SkinInfluences& w = robe->mesh.skin[v];
    for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
      if (w.bone[k] == kLHip || w.bone[k] == kLKnee) left += w.weight[k];
      if (w.bone[k] == kRHip || w.bone[k] == kRKnee) right += w.weight[k];
    }
    if (std::abs(p.x) < 0.01) {
      ++middle;
      blended += left > 0.3 && right > 0.3;
    }
    if (p.x > 0.09) {
      EXPECT_GT(left, 0.99) << "over the left leg at " << p.x << ", " << p.y;
    }
    if (p.x < -0.09) {
      EXPECT_GT(right, 0.99) << "over the right leg at " << p.x << ", " << p.y;
    }
  }
  EXPECT_GT(middle, 0) << "robe surface between the legs";
  EXPECT_EQ(blended, middle) << "the middle follows both legs";
  MannequinShape bad;
  bad.robe_hem_height_m = 1.2;
  EXPECT_FALSE(bad.validate().ok()) << "a hem above the hips is refused";
}

// The arm webs, combined with the robe in one variant: a valid template on its own implicit
// surface, the space between each upper arm (and, as far as the web reaches, the forearm) and the
// torso's side filled, the web skinned by the arm's bones and the torso's only, blended between
// them.
TEST(MannequinArmWeb, FillsTheSpaceBetweenArmAndTorsoAndCombinesWithTheRobe) {
  MannequinShape shape;
  shape.robe_hem_height_m = 0.30;
  shape.arm_web_reach = {1.0, 2.0};  // left: the upper arm; right: down to the wrist
  EXPECT_EQ(shape.name(), "mannequin_robe_web_l_web_r");
  const StatusOr<Template> variant = make_mannequin_variant(shape);
  ASSERT_TRUE(variant.ok()) << variant.status();
  const Status valid = validate_template(*variant);
  EXPECT_TRUE(valid.ok()) << valid;  // closed, manifold, genus 0, one UV chart, landmarks
  EXPECT_EQ(variant->name, "mannequin_robe_web_l_web_r");
  EXPECT_EQ(variant->landmarks.size(), mannequin().landmarks.size()) << "the same vocabulary";
  double worst = 0;
  for (const Vec3& p : variant->mesh.positions) {
    worst = std::max(worst, std::abs(mannequin_signed_distance(p, shape)));
  }
  EXPECT_LT(worst, 1e-4) << "the variant lies on its implicit surface (m)";

  // Between the middle of the upper arm and the chest's side: outside the plain body, inside
  // either web.
  for (const Vec3 between : {Vec3{0.228, 1.30, -0.01}, Vec3{-0.228, 1.30, -0.01}}) {
    EXPECT_GT(mannequin_signed_distance(between), 0.01) << between.x;
    EXPECT_LT(mannequin_signed_distance(between, shape), -0.01) << between.x;
  }
  // Between the forearm and the waist only where the web reaches the wrist (the right).
  const Vec3 below_left_forearm{0.36, 1.08, -0.01};
  EXPECT_GT(mannequin_signed_distance(below_left_forearm, shape), 0.01);
  EXPECT_LT(mannequin_signed_distance({-0.36, 1.08, -0.01}, shape), -0.005);
  EXPECT_LT(mannequin_signed_distance({0, 0.45, 0}, shape), -0.01) << "the robe is there too";

  // The web's surface (off the plain body) above the robe follows its arm and the torso only,
  // blended between them.
  int web_vertices = 0, blended = 0;
  for (int32_t v = 0; v < variant->mesh.vertex_count(); ++v) {
    const Vec3 p = variant->mesh.positions[v];
    if (mannequin_signed_distance(p) < 0.01 || p.y < 1.0) continue;
    const bool left = p.x > 0;
    double arm = 0, torso = 0;
    const SkinInfluences& w = variant->mesh.skin[v];
    for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
      const int b = w.bone[k];
      if (b == (left ? kLShoulder : kRShoulder) || b == (left ? kLElbow : kRElbow)) {
        arm += w.weight[k];
      } else if (b == kVl1 || b == kRoot) {
        torso += w.weight[k];
      }
    }
    ++web_vertices;
    EXPECT_NEAR(arm + torso, 1.0, 1e-9) << "web vertex at " << p.x << ", " << p.y;
    blended += arm > 0.25 && torso > 0.25;
  }
  EXPECT_GT(web_vertices, 40);
  EXPECT_GT(blended, web_vertices / 4) << "the web's middle follows arm and torso both";

  MannequinShape short_web;
  short_web.arm_web_reach = {0.5, 0};
  EXPECT_FALSE(short_web.validate().ok()) << "a web shorter than the upper arm is refused";
  MannequinShape long_web;
  long_web.arm_web_reach = {0, 2.5};
  EXPECT_FALSE(long_web.validate().ok()) << "a web past the wrist is refused";
  EXPECT_EQ(MannequinShape{}.name(), "mannequin");
}

}  // namespace
}  // namespace scanrig
