#pragma once
// Loose garments and hand-held props over a posed synthetic body: the ground truth for clothed
// and draped subjects, whose scan has surface that no surface over the body explains (a robe
// joining the legs, a cape spanning an arm and the torso, a staff in the hand).
//
// A garment is a drape: a sheet hung along a straight axis, its cross-sections perpendicular to
// the axis. Each cross-section is the support function of the body vertices it encloses at that
// height (so it lies outside them: a point at the support distance along a direction is on a
// supporting line of the slice), smoothed, plus an ease that grows towards the hem, plus folds
// that only add to the radius. Going down it never narrows (cloth hangs). The body faces the
// garment hides are removed from the clean surface: a scanner does not see the legs inside a robe.
//
//   skirt    knee length, from the waist, around both legs (one open tube)
//   robe     ankle length, joining the legs (one open tube)
//   cape     from the shoulders to the hips, around the back and over the left arm (one sheet)
//   sleeves  loose, shoulder to elbow, on both arms (two open tubes)
//   staff    a capsule held upright in the right hand, from near the floor to 0.5 m above it
//   shield   a flat ellipsoid on the outside of the left forearm
//   bag      an ellipsoid hanging from the right hand
//
//   Dressing d = dress_body(skeleton, pose, clean_body, GarmentKind::kRobe, PropKind::kStaff, 7);
#include <cstdint>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "mesh/triangle_mesh.h"
#include "model/skeleton.h"

namespace scanrig {

enum class GarmentKind { kNone = 0, kSkirt, kRobe, kCape, kSleeves };
enum class PropKind { kNone = 0, kStaff, kShield, kBag };

std::string_view garment_name(GarmentKind kind);  ///< "none", "skirt", "robe", "cape", "sleeves"
std::string_view prop_name(PropKind kind);        ///< "none", "staff", "shield", "bag"
/// InvalidArgument naming the accepted values for anything else.
StatusOr<GarmentKind> parse_garment(std::string_view name);
StatusOr<PropKind> parse_prop(std::string_view name);

struct Dressing {
  /// Open sheets (manifold, with boundary: the waist and the hem, a sleeve's two ends, the
  /// cape's rim), counter-clockwise seen from outside, each vertex skinned rigidly to the bone
  /// the garment hangs from.
  TriangleMesh garment;
  /// A closed manifold, skinned rigidly to the hand's or forearm's bone.
  TriangleMesh prop;
  /// Per face of the body: 1 where the garment covers it or the prop contains it.
  std::vector<uint8_t> hidden_body_faces;
};

/// Dresses `body` (the posed clean body, with per-vertex normals and skin weights, in `pose`).
/// The sheets' and the prop's triangles are about as large as the body's. Deterministic in
/// `seed`.
Dressing dress_body(const Skeleton& skeleton, const Pose& pose, const TriangleMesh& body,
                    GarmentKind garment, PropKind prop, uint64_t seed);

}  // namespace scanrig
