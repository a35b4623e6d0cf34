#pragma once
// Robust point matching (paper section 4, Eq. 13-18; docs/pipeline.md, "fit"): each vertex's
// candidate scan points (the k nearest in its normal's half-space, from a cache of 2k raw
// neighbours that is exact while the vertex stays near its last query), the Sinkhorn-balanced
// matches m_ij and the data force they give. One matcher serves every temperature of a fit;
// set_level() moves it to another scan level. Internal to the fit module.
//
//   Matcher matcher(x.size(), settings.k_nearest, settings.threads);
//   matcher.set_level(level);
//   matcher.update_candidates(x, vertex_normals, settings.min_normal_dot, true);
//   matcher.rpm_weights(t, slack_d * slack_d, settings.sinkhorn_iterations);
//   const double energy = matcher.data_force(x, force, 1.0);
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/vec.h"
#include "fit/scan_levels.h"

namespace scanrig::fit_detail {

class Matcher {
 public:
  Matcher(size_t vertices, int k, int threads);

  /// Matches against `level` from now on (the candidate caches start again).
  void set_level(const IndexedLevel* level);

  // Candidates: the k nearest raw neighbours that pass the half-space test. The cache of 2k
  // raw neighbours around the last query position q is exact as long as the k-th kept
  // distance d_k <= R - |x - q| (R: the distance from q to its 2k-th neighbour): every point
  // outside the cache is at least that far from x.
  void update_candidates(const std::vector<Vec3>& x, const std::vector<Vec3>& vn,
                         double min_normal_dot, bool use_normals);

  // Coverage (the scan side of the all-neighbours assignment): every point of the current
  // level also offers itself to its nearest vertex (among the 4 nearest, the first whose normal
  // half-space it lies in), so that scan regions no vertex has among its k nearest -- a nose
  // tip, a crown -- still pull the mesh while T is large. At low T their weight
  // exp(-d^2 / T) vanishes by itself. Only used on levels with few points (coarse levels),
  // where it costs one query per point against a kd-tree of the vertices.
  void add_reverse_candidates(const std::vector<Vec3>& x, const std::vector<Vec3>& vn,
                              double min_normal_dot, bool use_normals);

  // ICP: the nearest candidate with weight 1 (or none).
  void nearest_weights();

  // Eq. 17 weights, then Sinkhorn balancing (Eq. 14). Rows (vertices) are normalised with
  // their slack entry: sum_j m_ij + slack_i = 1. Columns (scan points) have the inequality
  // sum_i m_ij <= 1, i.e. a slack row entry that takes 1 - sum_i m_ij: a column is scaled only
  // when it is over-subscribed. The last sweep is a row normalisation, so the vertex
  // constraint holds exactly.
  void rpm_weights(double temperature, double slack_distance2, int sweeps);

  // The entropy term of Eq. 15, T sum m (log m - 1), of the current weights: for the report,
  // so it is asked once a temperature rather than computed at every iteration.
  double entropy_term(double temperature) const;

  // Eq. 18 data force sum_j m_ij (y_j - x_i); returns sum m_ij |y_j - x_i|^2.
  // With tangential_weight < 1 the part of y_j - x_i along the scan's tangent plane at y_j is
  // damped: a vertex is pulled onto the surface through the point rather than onto the point,
  // so the fit is not limited by the scan's sample spacing once sqrt(T) is below it.
  double data_force(const std::vector<Vec3>& x, std::vector<Vec3>& force,
                    double tangential_weight) const;

  /// The mean over the vertices of 1 - slack: the share of each vertex that is matched.
  double matched_fraction() const;

 private:
  void normalise_rows();

  static constexpr size_t kReverseSlots = 8;
  size_t k_, kq_, stride_;
  int threads_;
  const IndexedLevel* level_ = nullptr;
  std::vector<uint32_t> raw_idx_;
  // Each raw neighbour's position and normal (6 floats) beside its index: the cached test of a
  // vertex's 2k neighbours reads them in sequence, not from 2k places in the level.
  std::vector<float> raw_points_;
  std::vector<uint32_t> raw_count_;
  std::vector<Vec3> query_pos_;
  std::vector<double> query_radius_;
  std::vector<uint32_t> cand_;
  std::vector<double> m_;
  std::vector<uint32_t> count_;
  std::vector<double> slack_;
  std::vector<double> column_;
};

}  // namespace scanrig::fit_detail
