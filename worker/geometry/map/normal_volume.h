#pragma once
// Normal-volume mapping (paper section 5, Eq. 19; docs/pipeline.md, "map"): a point p is expressed
// as p = pc(a, b) + d nc(a, b) over the control mesh. For one face, p lies in the face's plane
// displaced by d, i.e. det[v_r + d n_r - p, v_s + d n_s - p, v_t + d n_t - p] = 0, a cubic in d
// (the paper linearises it; we solve it exactly), and then (a, b) follow from p in that plane.
//
//   SCANRIG_ASSIGN_OR_RETURN(NormalVolumeMapper mapper, NormalVolumeMapper::build(control, 0.05));
//   NormalVolumeMapping m = mapper.map(p);   // m.coordinates, m.solutions (> 1: a fold)
#include <cstdint>
#include <memory>
#include <vector>

#include "core/status.h"
#include "map/control_surface.h"
#include "mesh/triangle_mesh.h"

namespace scanrig {

struct NormalVolumeMapping {
  /// The solution with the smallest |d| among all faces whose normal volume contains p
  /// (face -1 when there is none within max_distance_m).
  NormalVolumeCoordinates coordinates;
  /// Distinct solutions found (their displacements differ by more than the fold tolerance):
  /// 0 = unmapped, 1 = injective here, > 1 = the scan folds over the control surface.
  int solutions = 0;
};

/// All roots of det[v_r + d n_r - p, ...] = 0 for one face with |d| <= max_distance_m, with
/// their (a, b), whether or not (a, b) lie inside the face (out: up to 3). Exposed for tests and
/// for the displacement image's seam handling (coordinates extended past a face's edges).
int solve_normal_volume_face(const TriangleMesh& control, const std::vector<Vec3>& normals,
                             int32_t face, Vec3 p, double max_distance_m,
                             NormalVolumeCoordinates out[3]);

/// A spatial index (uniform grid) over the faces' normal-volume bounding boxes for
/// |d| <= max_distance_m, and the per-point solve. Thread-safe queries.
class NormalVolumeMapper {
 public:
  /// `max_distance_m`: the normal volume's half-thickness; points farther from the control
  /// surface stay unmapped. `fold_tolerance_m`: solutions closer than this in d are the same
  /// point seen from two neighbouring faces (a point on a shared edge), not a fold.
  static StatusOr<NormalVolumeMapper> build(const TriangleMesh& control, double max_distance_m,
                                            double fold_tolerance_m = 1e-4);
  NormalVolumeMapper(NormalVolumeMapper&&) noexcept;
  NormalVolumeMapper& operator=(NormalVolumeMapper&&) noexcept;
  ~NormalVolumeMapper();

  NormalVolumeMapping map(Vec3 p) const;

  const std::vector<Vec3>& normals() const;
  double max_distance_m() const;

 private:
  struct Impl;
  explicit NormalVolumeMapper(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace scanrig
