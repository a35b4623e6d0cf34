// Surface refinement, the fit's last step (docs/pipeline.md, "fit"): after annealing, the
// control mesh is moved to straddle the scan's surface instead of being inscribed in its points.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <utility>

#include "fit/fit_detail.h"
#include "mesh/triangle_geometry.h"

namespace scanrig::fit_detail {
namespace {

// Point-to-surface matching after annealing (FitSettings::surface_refine_iterations): each scan
// point of `level` is matched to its closest point on the mesh (among the faces around its
// nearest vertex), and each vertex receives the barycentric-weighted mean of the normal
// residuals of the points on its faces. The fixed point has sum_j b_ij r_j = 0 at every vertex,
// which is the gradient condition of sum_j |r_j|^2 over the vertex positions: the piecewise-flat
// mesh straddles the scan instead of being inscribed in it.
class SurfaceRefiner {
 public:
  SurfaceRefiner(const std::vector<Face>& faces, size_t vertex_count, const ScanLevel& level,
                 double max_distance_m, bool use_normals, int threads)
      : faces_(faces),
        level_(level),
        max_distance2_(max_distance_m * max_distance_m),
        use_normals_(use_normals),
        threads_(threads) {
    ring_start_.assign(vertex_count + 1, 0);
    for (const Face& f : faces)
      for (int32_t v : f) ++ring_start_[static_cast<size_t>(v) + 1];
    for (size_t i = 0; i < vertex_count; ++i) ring_start_[i + 1] += ring_start_[i];
    ring_.resize(ring_start_.back());
    std::vector<uint32_t> fill(ring_start_.begin(), ring_start_.end() - 1);
    for (size_t f = 0; f < faces.size(); ++f)
      for (int32_t v : faces[f]) ring_[fill[static_cast<size_t>(v)]++] = static_cast<uint32_t>(f);
  }

  // Fills `step` with each vertex's mean normal residual (zero where no point matched) and
  // returns the RMS residual of the matched points (m) and their count. A point's face is the
  // closest of those around its nearest vertex at the first call, and kept (later calls measure
  // only it, a sixth of the point-triangle tests): refinement moves vertices by a fraction of
  // the final tolerance, far less than an edge.
  std::pair<double, int> residual_steps(const std::vector<Vec3>& x, std::vector<Vec3>& step) {
    const size_t nv = x.size();
    const bool first = nearest_.empty();
    if (first) {
      find_nearest_vertices(x);
      face_of_point_.assign(points_.size(), 0);
    }
    face_normals_.resize(faces_.size());
    for (size_t f = 0; f < faces_.size(); ++f) {
      const Face& t = faces_[f];
      face_normals_[f] = normalized(triangle_normal_scaled(x[static_cast<size_t>(t[0])],
                                                           x[static_cast<size_t>(t[1])],
                                                           x[static_cast<size_t>(t[2])]));
    }
    struct Accum {
      std::vector<Vec3> force;
      std::vector<double> weight;
      double sum2 = 0;
      double count = 0;
      int points = 0;
    };
    Accum parts[2];
    const int nparts = threads_ > 1 ? 2 : 1;
    for (int k = 0; k < nparts; ++k) {
      parts[k].force.assign(nv, Vec3{});
      parts[k].weight.assign(nv, 0.0);
    }
    parallel_for(points_.size(), nparts, [&](size_t begin, size_t end) {
      Accum& acc = parts[begin == 0 ? 0 : 1];
      for (size_t s = begin; s < end; ++s) {
        const size_t j = points_[s];
        const Vec3 p = level_.point(j);
        double best = std::numeric_limits<double>::infinity();
        uint32_t best_face = 0;
        ClosestPointOnTriangle best_hit;
        if (first) {
          const uint32_t nearest = nearest_[s];
          for (uint32_t r = ring_start_[nearest]; r < ring_start_[nearest + 1]; ++r) {
            const Face& t = faces_[ring_[r]];
            const ClosestPointOnTriangle hit =
                point_triangle_closest(p, x[static_cast<size_t>(t[0])],
                                       x[static_cast<size_t>(t[1])], x[static_cast<size_t>(t[2])]);
            if (hit.squared_distance < best) {
              best = hit.squared_distance;
              best_face = ring_[r];
              best_hit = hit;
            }
          }
          face_of_point_[s] = best_face;
        } else {
          best_face = face_of_point_[s];
          const Face& t = faces_[best_face];
          best_hit =
              point_triangle_closest(p, x[static_cast<size_t>(t[0])], x[static_cast<size_t>(t[1])],
                                     x[static_cast<size_t>(t[2])]);
          best = best_hit.squared_distance;
        }
        if (!(best <= max_distance2_)) continue;
        const Vec3 n = face_normals_[best_face];
        if (use_normals_ && dot(level_.point_normal(j), n) <= 0) continue;
        const double w = level_.weight[j];
        const double r = dot(p - best_hit.point, n);
        const Face& t = faces_[best_face];
        for (int k = 0; k < 3; ++k) {
          const double b = w * best_hit.barycentric[k];
          acc.force[static_cast<size_t>(t[static_cast<size_t>(k)])] += (b * r) * n;
          acc.weight[static_cast<size_t>(t[static_cast<size_t>(k)])] += b;
        }
        acc.sum2 += w * r * r;
        acc.count += w;
        ++acc.points;
      }
    });
    for (int k = 1; k < nparts; ++k) {
      for (size_t i = 0; i < nv; ++i) {
        parts[0].force[i] += parts[k].force[i];
        parts[0].weight[i] += parts[k].weight[i];
      }
      parts[0].sum2 += parts[k].sum2;
      parts[0].count += parts[k].count;
      parts[0].points += parts[k].points;
    }
    step.assign(nv, Vec3{});
    // A vertex needs about half a point's weight on its faces before its mean means anything.
    for (size_t i = 0; i < nv; ++i)
      if (parts[0].weight[i] >= 0.5) step[i] = parts[0].force[i] / parts[0].weight[i];
    const double rms = parts[0].count > 0 ? std::sqrt(parts[0].sum2 / parts[0].count) : 0;
    return {rms, parts[0].points};
  }

 private:
  // At most kPointsPerFace points per face (a regular subsample of the level, whose points are
  // in voxel order, so the subsample stays spread over the surface), each with its nearest
  // vertex.
  void find_nearest_vertices(const std::vector<Vec3>& x) {
    constexpr size_t kPointsPerFace = 5;
    const size_t n = level_.size();
    const size_t want = std::max<size_t>(1, kPointsPerFace * faces_.size());
    const double stride = n > want ? static_cast<double>(n) / static_cast<double>(want) : 1.0;
    points_.clear();
    for (double a = 0; a < static_cast<double>(n); a += stride)
      points_.push_back(static_cast<uint32_t>(a));
    cloud_.xyz.resize(3 * x.size());
    for (size_t i = 0; i < x.size(); ++i)
      for (int c = 0; c < 3; ++c)
        cloud_.xyz[3 * i + static_cast<size_t>(c)] = static_cast<float>(x[i][c]);
    VertexTree tree(3, cloud_, nanoflann::KDTreeSingleIndexAdaptorParams(16));
    nearest_.assign(points_.size(), 0);
    for (size_t s = 0; s < points_.size(); ++s) {
      float d2 = 0;
      tree.knnSearch(&level_.xyz[3 * static_cast<size_t>(points_[s])], 1, &nearest_[s], &d2);
    }
  }

  const std::vector<Face>& faces_;
  const ScanLevel& level_;
  double max_distance2_;
  bool use_normals_;
  int threads_;
  std::vector<uint32_t> ring_start_, ring_;
  std::vector<uint32_t> points_, nearest_;
  std::vector<uint32_t> face_of_point_;  // each point's closest face, from the first call
  std::vector<Vec3> face_normals_;
  VertexCloud cloud_;
};

}  // namespace

RefineLevel refine_level_for(const std::vector<IndexedLevel>& levels, double mean_edge_m) {
  const double spacing0 = levels[0].level->spacing_m;
  const double want = 0.25 * mean_edge_m;
  RefineLevel out;
  for (const IndexedLevel& l : levels)
    if (l.level->spacing_m <= want) out.level = l.level.get();
  if (out.level == nullptr || out.level->spacing_m < 0.5 * want) {
    if (spacing0 < 0.5 * want) {
      out.own = coarsen(*levels[0].level, want, voxel_origin(*levels[0].level));
      out.level = out.own.get();
    } else {
      out.level = levels[0].level.get();
    }
  }
  return out;
}

void refine_surface(FitRun& run, const ScanLevel& level) {
  const FitSettings& settings = run.settings;
  FitReport& report = run.report;
  std::vector<Vec3>& x = run.x;
  const double t_final = run.t_final_m2;
  const double spacing0 = run.levels[0].level->spacing_m;
  const ScanLevel* refine_level = &level;
  const double max_distance =
      settings.slack_distance_factor * std::max(std::sqrt(t_final), spacing0);
  const Stopwatch watch;
  SurfaceRefiner refiner(run.model.faces, x.size(), *refine_level, max_distance, run.use_normals,
                         settings.threads);
  const double lambda = run.lambda0 * settings.final_lambda_fraction;
  std::vector<Vec3> residual_step;
  for (int it = 0; it < settings.surface_refine_iterations; ++it) {
    if (cancelled_or_out_of_time(run)) break;
    const auto [rms, points] = refiner.residual_steps(x, residual_step);
    if (it == 0) report.surface_refine_rms_before_m = rms;
    report.surface_refine_rms_after_m = rms;
    report.surface_refine_points = points;
    const double largest = run.stepper.step(x, residual_step, lambda, report);
    ++report.surface_refine_iterations;
    ++report.iterations;
    if (largest <= settings.convergence_fraction * std::sqrt(t_final)) break;
  }
  report.surface_refine_seconds = watch.seconds();
  spdlog::debug(
      "surface refinement: {} iterations over {} of {} scan points (level spacing {:.2f} mm), "
      "residual RMS {:.3f} -> {:.3f} mm, {:.3f} s",
      report.surface_refine_iterations, report.surface_refine_points, refine_level->size(),
      1e3 * refine_level->spacing_m, 1e3 * report.surface_refine_rms_before_m,
      1e3 * report.surface_refine_rms_after_m, report.surface_refine_seconds);
}

}  // namespace scanrig::fit_detail
