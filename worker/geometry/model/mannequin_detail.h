#pragma once
// The mannequin's pieces (model/mannequin.h has the template): its anatomy, the implicit body
// and its polygonisation (mannequin_body.cpp; the remesh is mesh/isotropic_remesh.h) and
// the skin weights (mannequin_weights.cpp); mannequin.cpp rigs and labels the result. Internal
// to the model module.
#include <array>
#include <cmath>
#include <vector>

#include "core/vec.h"
#include "mesh/polygonise.h"
#include "mesh/triangle_mesh.h"
#include "model/mannequin.h"
#include "model/skeleton.h"

namespace scanrig::mannequin_detail {

inline constexpr double kPi = 3.14159265358979323846;
constexpr double deg(double d) { return d * kPi / 180.0; }

// ---- Anatomy (left side; the right side mirrors x) -------------------------------------------
// Proportions after Drillis & Contini for a 1.75 m adult.
inline constexpr double kArmDown = deg(40.0);  // A-pose: arms 40 degrees below horizontal
inline const Vec3 kArmDir{std::cos(kArmDown), -std::sin(kArmDown), 0.0};
// Palm normal (out of the palm): down and towards the body; thumbs point forward (+Z).
inline const Vec3 kPalmNormal{-std::sin(kArmDown), -std::cos(kArmDown), 0.0};
inline const Vec3 kThumbSide{0.0, 0.0, 1.0};

inline constexpr Vec3 kRootPos{0.0, 0.97, 0.0};
inline constexpr Vec3 kVl1Pos{0.0, 1.12, -0.03};
inline constexpr Vec3 kSkullbasePos{0.0, 1.56, -0.015};
inline constexpr Vec3 kScPos{0.025, 1.44, 0.035};
inline constexpr Vec3 kShoulderPos{0.185, 1.425, -0.01};
inline constexpr double kUpperArmLength = 0.29;
inline constexpr double kForearmLength = 0.25;
inline const Vec3 kElbowPos = kShoulderPos + kUpperArmLength * kArmDir;
inline const Vec3 kWristPos = kElbowPos + kForearmLength * kArmDir;
inline constexpr Vec3 kHipPos{0.09, 0.91, 0.0};
inline constexpr Vec3 kKneePos{0.095, 0.495, 0.01};
inline constexpr Vec3 kAnklePos{0.10, 0.08, -0.015};

inline Vec3 mirror(Vec3 p) { return {-p.x, p.y, p.z}; }
// A rotation axis (a pseudovector) mirrored so that the same angle means the mirrored motion:
// M exp([w]x) M = exp([-M w]x) for the reflection M = diag(-1, 1, 1).
inline Vec3 mirror_axis(Vec3 a) { return {a.x, -a.y, -a.z}; }

// ---- Body parts ------------------------------------------------------------------------------
// Parts label the surface for skin weights and set the remesher's edge length.
enum Part : int {
  kPartHead = 0,
  kPartNeck,
  kPartTorso,
  kPartUpperArmL,
  kPartForearmL,
  kPartHandL,
  kPartThighL,
  kPartShankL,
  kPartFootL,
  kPartUpperArmR,
  kPartForearmR,
  kPartHandR,
  kPartThighR,
  kPartShankR,
  kPartFootR,
  kPartRobe,  // the robe variant's tube around both legs (MannequinShape)
  kPartWebL,  // the arm-web variant's slab between the left arm and the torso
  kPartWebR,
  kPartCount
};
inline constexpr int kSidePartCount = 6;  // upper arm .. foot

using PartDistances = std::array<double, kPartCount>;

/// An arm web in the rest pose, on the left side (the right mirrors x): a triangle from the
/// shoulder joint to the arm's axis at `reach` (1 elbow, 2 wrist) and to a point inside the
/// torso's side at the height the arm's point has when the arm hangs (so the web spans the
/// angle the A-pose opens between arm and torso, and a hanging arm closes it).
struct ArmWeb {
  Vec3 shoulder;
  Vec3 arm;                 ///< on the arm's axis
  Vec3 torso;               ///< inside the torso
  double arm_length_m = 0;  ///< |arm - shoulder|
};
ArmWeb arm_web(double reach);

/// The whole body's signed distance (with the variant's garment, if `shape` has one). `parts`,
/// when given, receives every part's own distance (no culling; +infinity for a garment the
/// shape does not have).
double body_sdf(const MannequinShape& shape, Vec3 p, PartDistances* parts);
/// Newton steps onto the zero level set along the gradient.
Vec3 project_to_surface(const MannequinShape& shape, Vec3 p);
/// The remesher's target edge length at p: the parts' lengths blended with soft-min weights of
/// their distances, so the field is smooth across the joints.
double edge_length_field(const MannequinShape& shape, Vec3 p);

/// The polygonised body (mesh/polygonise.h) and the remeshed one share one type.
using SoupMesh = PolygonSoup;
using MeshData = PolygonSoup;

/// The zero set of body_sdf sampled on a grid of spacing h over the mannequin's box
/// (mesh/polygonise.h marching_tetrahedra): closed and 2-manifold.
PolygonSoup polygonise_body(const MannequinShape& shape, double h);

/// One-hot part labels diffused over the mesh graph, the 4 largest kept; a variant's garment
/// has its own blended weights, kept out of the diffusion.
std::vector<SkinInfluences> skin_weights(const MannequinShape& shape, const MeshData& m,
                                         const Skeleton& s);

}  // namespace scanrig::mannequin_detail
