#pragma once
// Animating the layered model (paper 6.2, Fig. 12-13): the control skeleton drives the control
// mesh by linear blend skinning (Eq. 1), and the detail surface is reconstructed over the
// deformed control mesh following its continuous interpolated normal (Eq. 19-20):
//   p = pc(a, b) + d nc(a, b)
// with (face, a, b, d) of every detail vertex fixed once on the rest-pose control mesh
// (reconstruct/reconstruct.h's binding). Because nc is continuous across the control mesh,
// the detail deforms smoothly as the control mesh does.
//
//   SCANRIG_ASSIGN_OR_RETURN(DetailAnimator anim,
//                            DetailAnimator::create(rest_control, skeleton, image, 3));
//   for (const Pose& pose : poses) { SCANRIG_ASSIGN_OR_RETURN(auto frame, anim.pose(pose)); }
#include <vector>

#include "core/status.h"
#include "map/displacement_image.h"
#include "mesh/triangle_mesh.h"
#include "model/skeleton.h"
#include "reconstruct/reconstruct.h"

namespace scanrig {

/// One animation frame.
struct AnimatedFrame {
  TriangleMesh control;  ///< the control mesh posed (positions, normals; UVs and skin kept)
  TriangleMesh detail;   ///< the reconstructed level over it (positions, normals, chart)
};

/// Reconstructs a level once on the rest pose and re-evaluates it on posed control meshes.
class DetailAnimator {
 public:
  /// `rest_control`: the (fitted) control mesh in the skeleton's rest pose with skin and a UV
  /// chart. Errors: FailedPrecondition if it has no skin; what validate_control_mesh and
  /// reconstruct_level report otherwise; an invalid skeleton.
  static StatusOr<DetailAnimator> create(const TriangleMesh& rest_control, const Skeleton& skeleton,
                                         const DisplacementImage& image, int level);

  /// Poses the control mesh and the detail. Errors: a pose with the wrong DOF count, a
  /// non-finite parameter, or a parameter outside the skeleton's bounds.
  StatusOr<AnimatedFrame> pose(const Pose& pose) const;

  const ReconstructedMesh& rest() const { return rest_; }
  const TriangleMesh& rest_control() const { return control_; }
  const Skeleton& skeleton() const { return skeleton_; }

 private:
  TriangleMesh control_;
  Skeleton skeleton_;
  ReconstructedMesh rest_;
};

}  // namespace scanrig
