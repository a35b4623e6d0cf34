#pragma once
// Exact closest points on a triangle mesh through an acceleration structure (paper section 6.1:
// the point-to-surface distance d(x, S) of Eq. 22-23, as Metro computes it).
//
//   SCANRIG_ASSIGN_OR_RETURN(ClosestPointIndex index, ClosestPointIndex::build(scan));
//   SurfaceHit hit = index.closest(p);            // hit.distance_m, hit.face, hit.point
//   hit = index.closest(q, kInf, hit.face);       // warm start from a nearby query's face
//
// Embree 3 builds the BVH (float boxes); the distance itself is computed in double by our own
// point-triangle callback, so the result is exact up to double rounding. Queries are thread-safe.
#include <cstdint>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

#include "core/status.h"
#include "mesh/triangle_mesh.h"

namespace scanrig {

/// The closest point of a mesh to a query point.
struct SurfaceHit {
  int32_t face = -1;                                            ///< -1: nothing within the radius
  Vec3 point;                                                   ///< on the surface
  Vec3 barycentric;                                             ///< of `point` in `face`
  double distance_m = std::numeric_limits<double>::infinity();  ///< |query - point|
  bool found() const { return face >= 0; }
};

class ClosestPointIndex {
 public:
  /// Builds the index over `mesh` (copied; the mesh may be discarded afterwards). Fails on an
  /// empty or structurally invalid mesh. Degenerate triangles are kept (their closest points
  /// are those of their edges).
  static StatusOr<ClosestPointIndex> build(const TriangleMesh& mesh);

  ClosestPointIndex(ClosestPointIndex&&) noexcept;
  ClosestPointIndex& operator=(ClosestPointIndex&&) noexcept;
  ~ClosestPointIndex();

  /// The closest point within `max_distance_m` (infinite by default). `hint_face`, if valid,
  /// seeds the search radius with the distance to that face: with coherent queries (samples of
  /// one triangle, then its neighbour) this prunes most of the tree.
  SurfaceHit closest(Vec3 p, double max_distance_m = std::numeric_limits<double>::infinity(),
                     int32_t hint_face = -1) const;

  /// Faces whose exact distance to `center` is at most `radius_m`, as (distance, face) sorted
  /// by distance. Returns false (and a partial list) when more than `limit` faces qualify: the
  /// caller should then fall back to closest() per point.
  bool faces_within(Vec3 center, double radius_m, size_t limit,
                    std::vector<std::pair<double, int32_t>>* out) const;

  /// The closest point to p among `candidates` (a faces_within(center, ...) list), skipping
  /// faces whose distance to `center` minus |p - center| already exceeds the best. Exact
  /// whenever the list holds every face within D(p) + |p - center| of center.
  SurfaceHit closest_among(Vec3 p, Vec3 center,
                           const std::vector<std::pair<double, int32_t>>& candidates) const;

  /// Exact squared distance from p to one face (and the closest point's barycentrics).
  double squared_distance_to_face(int32_t face, Vec3 p, Vec3* barycentric = nullptr) const;

  int32_t face_count() const;

 private:
  struct Impl;
  explicit ClosestPointIndex(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace scanrig
