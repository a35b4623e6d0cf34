#pragma once
// The scan as the fit sees it: a pyramid of levels (the full scan, then voxel averages of twice
// the spacing each), each with float points, normals, weights and a kd-tree, so that the
// candidates of a temperature T are searched at a spacing matched to sqrt(T) (FitSettings::
// coarse_to_fine; docs/pipeline.md, "fit"). Internal to the fit module: only fit's own files
// include it (it brings nanoflann).
#include <cstddef>
#include <cstdint>
#include <memory>
#include <nanoflann.hpp>
#include <vector>

#include "core/parallel.h"
#include "core/vec.h"
#include "fit/fit.h"
#include "mesh/triangle_mesh.h"

namespace scanrig::fit_detail {

// Float storage halves memory and cache traffic for the kd-tree; 1e-7 relative precision is
// 0.1 um over a 1 m body, far below any tolerance here.
struct ScanLevel {
  std::vector<float> xyz;     // 3 per point
  std::vector<float> normal;  // 3 per point, unit (or zero: unknown)
  std::vector<float> weight;  // scan points merged into this one (1 at level 0)
  double spacing_m = 0;       // typical distance between neighbouring points

  size_t size() const { return weight.size(); }
  Vec3 point(size_t j) const { return {xyz[3 * j], xyz[3 * j + 1], xyz[3 * j + 2]}; }
  Vec3 point_normal(size_t j) const {
    return {normal[3 * j], normal[3 * j + 1], normal[3 * j + 2]};
  }

  // nanoflann dataset adaptor (1.4 API).
  size_t kdtree_get_point_count() const { return size(); }
  float kdtree_get_pt(size_t idx, size_t dim) const { return xyz[3 * idx + dim]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;
  }
};

using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, ScanLevel>,
                                                   ScanLevel, 3, uint32_t>;

struct IndexedLevel {
  std::unique_ptr<ScanLevel> level;  // stable address: the tree keeps a reference
  std::unique_ptr<KdTree> tree;
};

/// A kd-tree over l.level (16 points a leaf).
void build_tree(IndexedLevel& l);

struct VertexCloud {
  std::vector<float> xyz;
  size_t kdtree_get_point_count() const { return xyz.size() / 3; }
  float kdtree_get_pt(size_t idx, size_t dim) const { return xyz[3 * idx + dim]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;
  }
};
using VertexTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, VertexCloud>,
                                        VertexCloud, 3, uint32_t>;

// Runs fn(begin, end) over two halves of [0, n) on up to `threads` threads (the caller's
// included); small ranges run inline. Callers accumulate per half (begin == 0 or not).
template <typename Fn>
void parallel_for(size_t n, int threads, Fn&& fn) {
  if (threads <= 1 || n < 256) {
    fn(size_t{0}, n);
    return;
  }
  const size_t half = n / 2;
  parallel_chunks(2, 2, [&](int64_t c) { c == 0 ? fn(size_t{0}, half) : fn(half, n); });
}

/// A level's spacing equals at most this many sqrt(T) when it serves temperature T.
inline constexpr double kLevelSpacingPerSqrtT = 1.25;

/// Level 0: the full scan, its normals (estimated where the scan has none) and its spacing.
IndexedLevel full_level(const PointCloud& scan);
/// Appends voxel averages of spacing 2, 4, 8... times level 0's, up to what sqrt(t_init) asks
/// for, while a level has more points than the model has vertices (and at least 16); their
/// kd-trees are built on up to `threads` threads.
void add_coarse_levels(std::vector<IndexedLevel>& levels, double t_init_m2, size_t vertex_count,
                       int threads);
/// The coarsest level whose spacing serves temperature t (level 0 when none is fine enough).
const IndexedLevel* level_for(const std::vector<IndexedLevel>& levels, double t_m2);

/// Median distance from a sample of points to their nearest other point.
double estimate_spacing(const IndexedLevel& l);
/// The corner of the voxel grids: 1 mm below the smallest coordinates of the level's points.
Vec3 voxel_origin(const ScanLevel& level);
/// Voxel-averages `fine` into cells of `voxel` m, normal octants kept apart.
std::unique_ptr<ScanLevel> coarsen(const ScanLevel& fine, double voxel, Vec3 origin);
/// PCA normals over 10 neighbours, oriented away from the centroid.
void estimate_normals(IndexedLevel& l);
/// Each vertex's distance to its nearest point of `full`: mean, RMS and largest.
FitDistances vertex_distances(const IndexedLevel& full, const std::vector<Vec3>& x);

}  // namespace scanrig::fit_detail
