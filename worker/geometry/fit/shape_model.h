#pragma once
// The shape-constrained deformable model in face-based frames (paper section 4.1, Eq. 10-12;
// docs/pipeline.md, "fit").
//
// For every triangle f = (a, b, c) the frame is the triangle (p, q, r) of the "outer" vertices
// of the three faces that share an edge with f (the vertex of each neighbour that is not on
// the shared edge). Each corner v of f is stored in that frame as
//
//     v = p + alpha (q - p) + beta (r - p) + h * s * n,     s = sqrt(|(q - p) x (r - p)|),
//
// with n the frame's unit normal. The height is normalised by the frame's linear size s (the
// square root of twice its area): x_f(alpha, beta, h) is then covariant under every similarity
// transform of the frame (rotation, translation and *uniform scale*), so a limb that the data
// asks to grow or shrink uniformly costs no internal energy. With an unnormalised height the
// constraint would keep the bulge of each neighbourhood at its template size in millimetres and
// resist exactly that scaling (a uniformly scaled patch would be predicted flatter or bulgier
// than it is).
//
// Boundary faces (an edge without a neighbour) and faces whose outer vertices coincide (e.g. a
// tetrahedron) get a substitute frame vertex: the 1-ring neighbour of the missing edge's end
// points that lies closest to the edge's mirror of the opposite corner. Faces whose frame is
// still degenerate carry no constraint (counted in ShapeModelStats).
//
// Usage:
//   SCANRIG_ASSIGN_OR_RETURN(ShapeModel model, ShapeModel::build(registered_mesh));
//   std::vector<Vec3> target(n);
//   model.mean_prediction(x, target);   // per vertex: mean over faces of x_f(alpha0, beta0, h0)
//   // Eq. 12 force: lambda * (target[i] - x[i])  ==  lambda * sum_f (x_f - x_i) / N_i
#include <cstdint>
#include <span>
#include <vector>

#include "core/status.h"
#include "mesh/triangle_mesh.h"

namespace scanrig {

struct ShapeModelStats {
  int faces = 0;
  int faces_with_substitute_frame = 0;  ///< boundary or coincident outer vertices
  int faces_without_frame = 0;          ///< degenerate even after substitution: unconstrained
  int vertices_unconstrained = 0;       ///< no constrained face around them (N_i = 0)
  double max_coefficient = 0;           ///< largest |alpha|, |beta|, |h| kept
};

class ShapeModel {
 public:
  /// Stores the default local shape (alpha0, beta0, h0) of every (vertex, face) pair of `rest`.
  /// Fails on an invalid mesh (index out of range, repeated corner) or one without faces.
  static StatusOr<ShapeModel> build(const TriangleMesh& rest);

  int vertex_count() const { return static_cast<int>(valence_.size()); }
  const ShapeModelStats& stats() const { return stats_; }
  /// N_i: the number of constrained faces around vertex i (its valence for interior vertices).
  int valence(int i) const { return valence_[static_cast<size_t>(i)]; }

  /// target[i] = (1 / N_i) sum_{f ∋ i} x_f(alpha0, beta0, h0) for the current positions x;
  /// target[i] = x[i] where N_i = 0. Both spans have vertex_count() entries.
  void mean_prediction(std::span<const Vec3> x, std::span<Vec3> target) const;

  /// Eq. 10: S(x) = sum_i sum_{f ∋ i} |x_i - x_f(alpha0, beta0, h0)|^2 / N_i, m^2.
  double energy(std::span<const Vec3> x) const;

 private:
  struct FaceFrame {
    std::array<int32_t, 3> corner;  ///< the face's vertices
    std::array<int32_t, 3> frame;   ///< p, q, r
    std::array<Vec3, 3> coords;     ///< (alpha, beta, h) of each corner
  };
  template <typename Visit>
  void for_each_prediction(std::span<const Vec3> x, Visit&& visit) const;

  std::vector<FaceFrame> frames_;
  std::vector<int32_t> valence_;
  ShapeModelStats stats_;
};

}  // namespace scanrig
