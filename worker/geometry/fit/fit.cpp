#include "fit/fit.h"

#include <spdlog/spdlog.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <nanoflann.hpp>
#include <numbers>
#include <thread>
#include <unordered_map>
#include <utility>

#include "core/parallel.h"
#include "fit/shape_model.h"
#include "mesh/triangle_geometry.h"

namespace scanrig {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// ---- Scan levels: points, normals and a kd-tree each --------------------------------------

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

void build_tree(IndexedLevel& l) {
  l.tree = std::make_unique<KdTree>(3, *l.level, nanoflann::KDTreeSingleIndexAdaptorParams(16));
}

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

// Median distance from a sample of points to their nearest other point.
double estimate_spacing(const IndexedLevel& l) {
  const size_t n = l.level->size();
  if (n < 2) return 0;
  const size_t samples = std::min<size_t>(n, 1000);
  std::vector<double> d;
  d.reserve(samples);
  for (size_t s = 0; s < samples; ++s) {
    const size_t j = s * n / samples;
    uint32_t idx[2];
    float dist[2];
    const size_t found = l.tree->knnSearch(&l.level->xyz[3 * j], 2, idx, dist);
    if (found == 2) d.push_back(std::sqrt(static_cast<double>(dist[1])));
  }
  if (d.empty()) return 0;
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

// Voxel-averages `fine` into cells of `voxel` m. Points with normals in different octants stay
// apart, so the front and back of a thin part (an arm against the torso, a finger) are not
// merged into a point between them.
std::unique_ptr<ScanLevel> coarsen(const ScanLevel& fine, double voxel, Vec3 origin) {
  const size_t n = fine.size();
  std::vector<std::pair<uint64_t, uint32_t>> keyed(n);
  for (size_t j = 0; j < n; ++j) {
    const Vec3 p = fine.point(j);
    const auto ix = static_cast<uint64_t>(std::max(0.0, std::floor((p.x - origin.x) / voxel)));
    const auto iy = static_cast<uint64_t>(std::max(0.0, std::floor((p.y - origin.y) / voxel)));
    const auto iz = static_cast<uint64_t>(std::max(0.0, std::floor((p.z - origin.z) / voxel)));
    const uint64_t oct = (fine.normal[3 * j] < 0 ? 1u : 0u) |
                         (fine.normal[3 * j + 1] < 0 ? 2u : 0u) |
                         (fine.normal[3 * j + 2] < 0 ? 4u : 0u);
    const uint64_t key =
        ((ix & 0xFFFFF) << 43) | ((iy & 0xFFFFF) << 23) | ((iz & 0xFFFFF) << 3) | oct;
    keyed[j] = {key, static_cast<uint32_t>(j)};
  }
  std::sort(keyed.begin(), keyed.end());
  auto out = std::make_unique<ScanLevel>();
  for (size_t a = 0; a < n;) {
    size_t b = a;
    Vec3 p{}, nn{};
    double w = 0;
    while (b < n && keyed[b].first == keyed[a].first) {
      const size_t j = keyed[b].second;
      const double wj = fine.weight[j];
      p += wj * fine.point(j);
      nn += wj * fine.point_normal(j);
      w += wj;
      ++b;
    }
    p = p / w;
    nn = normalized(nn);
    for (int c = 0; c < 3; ++c) {
      out->xyz.push_back(static_cast<float>(p[c]));
      out->normal.push_back(static_cast<float>(nn[c]));
    }
    out->weight.push_back(static_cast<float>(w));
    a = b;
  }
  out->spacing_m = voxel;
  return out;
}

// PCA normals over 10 neighbours, oriented away from the centroid (an approximation for clouds
// that come without normals; meshes and most scanners give real ones).
void estimate_normals(IndexedLevel& l) {
  ScanLevel& s = *l.level;
  const size_t n = s.size();
  Vec3 centroid{};
  for (size_t j = 0; j < n; ++j) centroid += s.point(j);
  centroid = centroid / static_cast<double>(n);
  constexpr size_t kK = 10;
  for (size_t j = 0; j < n; ++j) {
    uint32_t idx[kK];
    float dist[kK];
    const size_t found = l.tree->knnSearch(&s.xyz[3 * j], kK, idx, dist);
    Vec3 mean{};
    for (size_t a = 0; a < found; ++a) mean += s.point(idx[a]);
    mean = mean / static_cast<double>(std::max<size_t>(found, 1));
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (size_t a = 0; a < found; ++a) {
      const Vec3 d = s.point(idx[a]) - mean;
      const Eigen::Vector3d e(d.x, d.y, d.z);
      cov += e * e.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov);
    const Eigen::Vector3d ev = solver.eigenvectors().col(0);
    Vec3 nn{ev.x(), ev.y(), ev.z()};
    if (dot(nn, s.point(j) - centroid) < 0) nn = -nn;
    for (int c = 0; c < 3; ++c)
      s.normal[3 * j + static_cast<size_t>(c)] = static_cast<float>(nn[c]);
  }
}

// ---- Mesh helpers ----------------------------------------------------------------------------

void vertex_normals(const std::vector<Face>& faces, const std::vector<Vec3>& x,
                    std::vector<Vec3>& n) {
  std::fill(n.begin(), n.end(), Vec3{});
  for (const Face& f : faces) {
    const Vec3 a = x[static_cast<size_t>(f[0])], b = x[static_cast<size_t>(f[1])],
               c = x[static_cast<size_t>(f[2])];
    const Vec3 fn = cross(b - a, c - a);
    for (int32_t v : f) n[static_cast<size_t>(v)] += fn;
  }
  for (Vec3& v : n) v = normalized(v);
}

FitDistances vertex_distances(const IndexedLevel& full, const std::vector<Vec3>& x) {
  FitDistances d;
  if (x.empty()) return d;
  double sum = 0, sum2 = 0, mx = 0;
  for (const Vec3& p : x) {
    const float q[3] = {static_cast<float>(p.x), static_cast<float>(p.y), static_cast<float>(p.z)};
    uint32_t idx;
    float dist;
    full.tree->knnSearch(q, 1, &idx, &dist);
    const double e = distance(p, full.level->point(idx));
    sum += e;
    sum2 += e * e;
    mx = std::max(mx, e);
  }
  d.mean_m = sum / static_cast<double>(x.size());
  d.rms_m = std::sqrt(sum2 / static_cast<double>(x.size()));
  d.max_m = mx;
  return d;
}

// ---- The matcher: cached k-nearest candidates and Sinkhorn-balanced matches ------------------

class Matcher {
 public:
  Matcher(size_t vertices, int k, int threads)
      : k_(static_cast<size_t>(k)),
        kq_(2 * static_cast<size_t>(k)),
        stride_(k_ + kReverseSlots),
        threads_(threads),
        raw_idx_(vertices * kq_),
        raw_count_(vertices, 0),
        query_pos_(vertices),
        query_radius_(vertices, 0),
        cand_(vertices * stride_),
        m_(vertices * stride_),
        count_(vertices, 0),
        slack_(vertices, 1) {}

  void set_level(const IndexedLevel* level) {
    level_ = level;
    std::fill(raw_count_.begin(), raw_count_.end(), 0);  // invalidate the caches
    column_.assign(level->level->size(), 0.0);
  }

  // Candidates: the k nearest raw neighbours that pass the half-space test. The cache of 2k
  // raw neighbours around the last query position q is exact as long as the k-th kept
  // distance d_k <= R - |x - q| (R: the distance from q to its 2k-th neighbour): every point
  // outside the cache is at least that far from x.
  void update_candidates(const std::vector<Vec3>& x, const std::vector<Vec3>& vn,
                         double min_normal_dot, bool use_normals) {
    const ScanLevel& s = *level_->level;
    parallel_for(x.size(), threads_, [&](size_t begin, size_t end) {
      std::vector<float> dist(kq_);
      std::vector<std::pair<double, uint32_t>> tmp(kq_);
      for (size_t i = begin; i < end; ++i) {
        for (int attempt = 0; attempt < 2; ++attempt) {
          const bool cached = raw_count_[i] > 0;
          if (!cached || attempt == 1) {
            const float q[3] = {static_cast<float>(x[i].x), static_cast<float>(x[i].y),
                                static_cast<float>(x[i].z)};
            const size_t found = level_->tree->knnSearch(q, kq_, &raw_idx_[i * kq_], dist.data());
            raw_count_[i] = static_cast<uint32_t>(found);
            query_pos_[i] = x[i];
            query_radius_[i] = (found == kq_ && found < s.size())
                                   ? std::sqrt(static_cast<double>(dist[found - 1]))
                                   : std::numeric_limits<double>::infinity();
          }
          size_t kept = 0;
          for (size_t a = 0; a < raw_count_[i]; ++a) {
            const uint32_t j = raw_idx_[i * kq_ + a];
            if (use_normals && dot(s.point_normal(j), vn[i]) <= min_normal_dot) continue;
            tmp[kept++] = {squared_norm(s.point(j) - x[i]), j};
          }
          const size_t keep = std::min(kept, k_);
          std::partial_sort(tmp.begin(), tmp.begin() + static_cast<std::ptrdiff_t>(keep),
                            tmp.begin() + static_cast<std::ptrdiff_t>(kept));
          const double moved = distance(x[i], query_pos_[i]);
          const double dk =
              keep == k_ ? std::sqrt(tmp[keep - 1].first) : std::numeric_limits<double>::infinity();
          const bool exact = dk <= query_radius_[i] - moved ||
                             query_radius_[i] == std::numeric_limits<double>::infinity();
          if (exact || attempt == 1) {
            count_[i] = static_cast<uint32_t>(keep);
            for (size_t a = 0; a < keep; ++a) {
              cand_[i * stride_ + a] = tmp[a].second;
              m_[i * stride_ + a] = tmp[a].first;  // squared distance until weights are computed
            }
            break;
          }
        }
      }
    });
  }

  // Coverage (the scan side of the all-neighbours assignment): every point of the current
  // level also offers itself to its nearest vertex (among the 4 nearest, the first whose normal
  // half-space it lies in), so that scan regions no vertex has among its k nearest -- a nose
  // tip, a crown -- still pull the mesh while T is large. At low T their weight
  // exp(-d^2 / T) vanishes by itself. Only used on levels with few points (coarse levels),
  // where it costs one query per point against a kd-tree of the vertices.
  void add_reverse_candidates(const std::vector<Vec3>& x, const std::vector<Vec3>& vn,
                              double min_normal_dot, bool use_normals) {
    const ScanLevel& s = *level_->level;
    VertexCloud vc;
    vc.xyz.resize(3 * x.size());
    for (size_t i = 0; i < x.size(); ++i)
      for (int c = 0; c < 3; ++c)
        vc.xyz[3 * i + static_cast<size_t>(c)] = static_cast<float>(x[i][c]);
    VertexTree tree(3, vc, nanoflann::KDTreeSingleIndexAdaptorParams(16));
    constexpr size_t kQ = 4;
    for (size_t j = 0; j < s.size(); ++j) {
      uint32_t idx[kQ];
      float dist[kQ];
      const size_t found = tree.knnSearch(&s.xyz[3 * j], kQ, idx, dist);
      for (size_t a = 0; a < found; ++a) {
        const size_t i = idx[a];
        if (use_normals && dot(s.point_normal(j), vn[i]) <= min_normal_dot) continue;
        const size_t c = count_[i];
        bool present = false;
        for (size_t b = 0; b < c; ++b)
          if (cand_[i * stride_ + b] == j) present = true;
        if (present) break;
        const double d2 = static_cast<double>(dist[a]);
        if (c < stride_) {
          cand_[i * stride_ + c] = static_cast<uint32_t>(j);
          m_[i * stride_ + c] = d2;
          ++count_[i];
        } else {
          // Full: replace the farthest reverse candidate if this one is nearer.
          size_t worst = k_;
          for (size_t b = k_; b < stride_; ++b)
            if (m_[i * stride_ + b] > m_[i * stride_ + worst]) worst = b;
          if (worst < stride_ && d2 < m_[i * stride_ + worst]) {
            cand_[i * stride_ + worst] = static_cast<uint32_t>(j);
            m_[i * stride_ + worst] = d2;
          }
        }
        break;
      }
    }
  }

  // ICP: the nearest candidate with weight 1 (or none).
  void nearest_weights() {
    for (size_t i = 0; i < count_.size(); ++i) {
      if (count_[i] > 0) {
        count_[i] = 1;
        m_[i * stride_] = 1;
        slack_[i] = 0;
      } else {
        slack_[i] = 1;
      }
    }
  }

  // Eq. 17 weights, then Sinkhorn balancing (Eq. 14). Rows (vertices) are normalised with
  // their slack entry: sum_j m_ij + slack_i = 1. Columns (scan points) have the inequality
  // sum_i m_ij <= 1, i.e. a slack row entry that takes 1 - sum_i m_ij: a column is scaled only
  // when it is over-subscribed. The last sweep is a row normalisation, so the vertex
  // constraint holds exactly. Returns the entropy term T sum m (log m - 1).
  double rpm_weights(double temperature, double slack_distance2, int sweeps) {
    const size_t n = count_.size();
    for (size_t i = 0; i < n; ++i) {
      const size_t c = count_[i];
      if (c == 0) {
        slack_[i] = 1;
        continue;
      }
      // Rows are scale invariant under Sinkhorn: subtract the smallest distance so exp()
      // cannot underflow to 0/0 at low temperature.
      double d0 = m_[i * stride_];
      for (size_t a = 1; a < c; ++a) d0 = std::min(d0, m_[i * stride_ + a]);
      for (size_t a = 0; a < c; ++a)
        m_[i * stride_ + a] = std::exp(-(m_[i * stride_ + a] - d0) / temperature);
      slack_[i] = std::exp(std::clamp(-(slack_distance2 - d0) / temperature, -700.0, 700.0));
    }
    for (int sweep = 0; sweep < sweeps; ++sweep) {
      normalise_rows();
      // Columns.
      for (size_t i = 0; i < n; ++i)
        for (size_t a = 0; a < count_[i]; ++a)
          column_[cand_[i * stride_ + a]] += m_[i * stride_ + a];
      for (size_t i = 0; i < n; ++i)
        for (size_t a = 0; a < count_[i]; ++a) {
          const double cs = column_[cand_[i * stride_ + a]];
          if (cs > 1) m_[i * stride_ + a] /= cs;
        }
      for (size_t i = 0; i < n; ++i)
        for (size_t a = 0; a < count_[i]; ++a) column_[cand_[i * stride_ + a]] = 0;
    }
    normalise_rows();
    double entropy = 0;
    for (size_t i = 0; i < n; ++i)
      for (size_t a = 0; a < count_[i]; ++a) {
        const double m = m_[i * stride_ + a];
        if (m > 0) entropy += m * (std::log(m) - 1);
      }
    return temperature * entropy;
  }

  // Eq. 18 data force sum_j m_ij (y_j - x_i); returns sum m_ij |y_j - x_i|^2.
  // With tangential_weight < 1 the part of y_j - x_i along the scan's tangent plane at y_j is
  // damped: a vertex is pulled onto the surface through the point rather than onto the point,
  // so the fit is not limited by the scan's sample spacing once sqrt(T) is below it.
  double data_force(const std::vector<Vec3>& x, std::vector<Vec3>& force,
                    double tangential_weight) const {
    const ScanLevel& s = *level_->level;
    double energy = 0;
    for (size_t i = 0; i < x.size(); ++i) {
      Vec3 f{};
      for (size_t a = 0; a < count_[i]; ++a) {
        const uint32_t j = cand_[i * stride_ + a];
        Vec3 d = s.point(j) - x[i];
        if (tangential_weight < 1) {
          const Vec3 n = s.point_normal(j);
          const Vec3 along = dot(d, n) * n;
          d = along + tangential_weight * (d - along);
        }
        f += m_[i * stride_ + a] * d;
        energy += m_[i * stride_ + a] * squared_norm(d);
      }
      force[i] = f;
    }
    return energy;
  }

  double matched_fraction() const {
    double sum = 0;
    for (double s : slack_) sum += 1 - s;
    return slack_.empty() ? 0 : sum / static_cast<double>(slack_.size());
  }

 private:
  void normalise_rows() {
    for (size_t i = 0; i < count_.size(); ++i) {
      const size_t c = count_[i];
      if (c == 0) continue;
      double z = slack_[i];
      for (size_t a = 0; a < c; ++a) z += m_[i * stride_ + a];
      const double inv = 1 / z;
      for (size_t a = 0; a < c; ++a) m_[i * stride_ + a] *= inv;
      slack_[i] *= inv;
    }
  }

  static constexpr size_t kReverseSlots = 8;
  size_t k_, kq_, stride_;
  int threads_;
  const IndexedLevel* level_ = nullptr;
  std::vector<uint32_t> raw_idx_;
  std::vector<uint32_t> raw_count_;
  std::vector<Vec3> query_pos_;
  std::vector<double> query_radius_;
  std::vector<uint32_t> cand_;
  std::vector<double> m_;
  std::vector<uint32_t> count_;
  std::vector<double> slack_;
  std::vector<double> column_;
};

// ---- Surface refinement ----------------------------------------------------------------------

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
  // returns the RMS residual of the matched points (m) and their count. The candidate faces of a
  // point (those around its nearest vertex) are found at the first call and kept: refinement
  // moves vertices by a fraction of the final tolerance, far less than an edge.
  std::pair<double, int> residual_steps(const std::vector<Vec3>& x, std::vector<Vec3>& step) {
    const size_t nv = x.size();
    if (nearest_.empty()) find_nearest_vertices(x);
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
        const uint32_t nearest = nearest_[s];
        const Vec3 p = level_.point(j);
        double best = std::numeric_limits<double>::infinity();
        uint32_t best_face = 0;
        ClosestPointOnTriangle best_hit;
        for (uint32_t r = ring_start_[nearest]; r < ring_start_[nearest + 1]; ++r) {
          const Face& t = faces_[ring_[r]];
          const ClosestPointOnTriangle hit =
              point_triangle_closest(p, x[static_cast<size_t>(t[0])], x[static_cast<size_t>(t[1])],
                                     x[static_cast<size_t>(t[2])]);
          if (hit.squared_distance < best) {
            best = hit.squared_distance;
            best_face = ring_[r];
            best_hit = hit;
          }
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
  std::vector<Vec3> face_normals_;
  VertexCloud cloud_;
};

// ---- Fold guard ------------------------------------------------------------------------------

// Keeps every explicit step free of new folds and slivers: after a step, a face is bad when it
// is folded (its normal against the summed normals of its edge neighbours, the MeshQuality
// criterion), has (nearly) zero area, or has an angle below `min_angle` -- and was none of these
// in the input. The vertices of a bad face and of its edge neighbours have their steps halved,
// and after kShrinkPasses halvings reverted; a face whose closure is fully reverted is back in
// the previous (good) state, so the loop ends with no bad face. The data and shape forces
// then move those vertices again at the next iteration, from a fold-free configuration.
class FoldGuard {
 public:
  FoldGuard(const std::vector<Face>& faces, const std::vector<Vec3>& x0, double min_angle_fraction,
            double reference_min_angle)
      : faces_(faces) {
    const size_t nf = faces.size();
    neighbours_.assign(nf, {-1, -1, -1});
    std::unordered_map<uint64_t, std::pair<int32_t, int>> open;
    open.reserve(2 * nf);
    for (size_t f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k) {
        const auto u = static_cast<uint32_t>(faces[f][static_cast<size_t>(k)]);
        const auto v = static_cast<uint32_t>(faces[f][static_cast<size_t>((k + 1) % 3)]);
        const uint64_t key = (static_cast<uint64_t>(std::min(u, v)) << 32) | std::max(u, v);
        auto [it, fresh] = open.try_emplace(key, static_cast<int32_t>(f), k);
        if (!fresh && it->second.first >= 0) {
          const auto g = static_cast<size_t>(it->second.first);
          neighbours_[f][static_cast<size_t>(k)] = static_cast<int32_t>(g);
          neighbours_[g][static_cast<size_t>(it->second.second)] = static_cast<int32_t>(f);
          it->second.first = -1;  // a third face on the edge: non-manifold, left unpaired
        }
      }
    double min_angle = std::numbers::pi;
    normals_.resize(nf);
    std::vector<double> angle0(nf);
    for (size_t f = 0; f < nf; ++f) {
      normals_[f] = scaled_normal(x0, f);
      angle0[f] = smallest_angle(x0, f);
      min_angle = std::min(min_angle, angle0[f]);
    }
    if (reference_min_angle > 0) min_angle = reference_min_angle;
    // Never below MeshQuality's degenerate threshold of 0.1 degree (with a margin). A face that
    // starts below the floor (the registration sheared it) may not get any worse.
    const double floor = std::max(min_angle_fraction * min_angle, 0.12 * std::numbers::pi / 180);
    cos_floor_.resize(nf);
    for (size_t f = 0; f < nf; ++f) cos_floor_[f] = std::cos(std::min(floor, angle0[f]));
    exempt_.resize(nf);
    for (size_t f = 0; f < nf; ++f) exempt_[f] = bad(x0, f);
  }

  // Repairs x (after a step from x_old); returns the number of vertices held back.
  int repair(const std::vector<Vec3>& x_old, std::vector<Vec3>& x) {
    const size_t nf = faces_.size();
    for (size_t f = 0; f < nf; ++f) normals_[f] = scaled_normal(x, f);
    std::vector<size_t> bad_faces;
    for (size_t f = 0; f < nf; ++f)
      if (!exempt_[f] && bad(x, f)) bad_faces.push_back(f);
    if (bad_faces.empty()) return 0;
    held_.assign(x.size(), 0);
    int held = 0;
    for (int pass = 0; !bad_faces.empty(); ++pass) {
      touched_.clear();
      for (size_t f : bad_faces) {
        close_over(f);
        for (int32_t g : neighbours_[f])
          if (g >= 0) close_over(static_cast<size_t>(g));
      }
      for (int32_t v : touched_) {
        const auto i = static_cast<size_t>(v);
        if (held_[i] == 0) ++held;
        held_[i] = 2;
        x[i] = pass < kShrinkPasses ? x_old[i] + 0.5 * (x[i] - x_old[i]) : x_old[i];
      }
      // Re-examine the faces around the moved vertices (and their neighbours).
      std::vector<size_t> check;
      for (int32_t v : touched_) held_[static_cast<size_t>(v)] = 1;
      for (size_t f = 0; f < nf; ++f) {
        const Face& fc = faces_[f];
        if (held_[static_cast<size_t>(fc[0])] == 1 || held_[static_cast<size_t>(fc[1])] == 1 ||
            held_[static_cast<size_t>(fc[2])] == 1)
          normals_[f] = scaled_normal(x, f);
      }
      bad_faces.clear();
      for (size_t f = 0; f < nf; ++f)
        if (!exempt_[f] && near_touched(f) && bad(x, f)) bad_faces.push_back(f);
      for (int32_t v : touched_) held_[static_cast<size_t>(v)] = 2;
      if (pass > static_cast<int>(x.size()) + kShrinkPasses) break;  // cannot happen; a bound
    }
    return held;
  }

 private:
  static constexpr int kShrinkPasses = 2;

  Vec3 scaled_normal(const std::vector<Vec3>& x, size_t f) const {
    const Face& t = faces_[f];
    const Vec3 a = x[static_cast<size_t>(t[0])];
    return cross(x[static_cast<size_t>(t[1])] - a, x[static_cast<size_t>(t[2])] - a);
  }
  double smallest_angle(const std::vector<Vec3>& x, size_t f) const {
    const Face& t = faces_[f];
    double m = std::numbers::pi;
    for (int k = 0; k < 3; ++k) {
      const Vec3 p = x[static_cast<size_t>(t[static_cast<size_t>(k)])];
      const Vec3 e1 = x[static_cast<size_t>(t[static_cast<size_t>((k + 1) % 3)])] - p;
      const Vec3 e2 = x[static_cast<size_t>(t[static_cast<size_t>((k + 2) % 3)])] - p;
      if (!(squared_norm(e1) > 0 && squared_norm(e2) > 0)) return 0;
      m = std::min(m, std::atan2(norm(cross(e1, e2)), dot(e1, e2)));
    }
    return m;
  }
  // Uses normals_ (current for f and its neighbours).
  bool bad(const std::vector<Vec3>& x, size_t f) const {
    const Vec3 n = normals_[f];
    if (!(0.5 * norm(n) >= 1e-12)) return true;
    Vec3 around{};
    for (int32_t g : neighbours_[f])
      if (g >= 0) around += normals_[static_cast<size_t>(g)];
    if (dot(n, around) < 0) return true;
    return has_angle_below(x, f, cos_floor_[f]);
  }
  // Whether a corner angle of face f is below acos(cos_floor) (a floor below 90 degrees):
  // cos(angle) > cos_floor, compared squared, without the atan2 of smallest_angle() -- this runs
  // for every face at every iteration.
  bool has_angle_below(const std::vector<Vec3>& x, size_t f, double cos_floor) const {
    const Face& t = faces_[f];
    for (int k = 0; k < 3; ++k) {
      const Vec3 p = x[static_cast<size_t>(t[static_cast<size_t>(k)])];
      const Vec3 e1 = x[static_cast<size_t>(t[static_cast<size_t>((k + 1) % 3)])] - p;
      const Vec3 e2 = x[static_cast<size_t>(t[static_cast<size_t>((k + 2) % 3)])] - p;
      const double l1 = squared_norm(e1), l2 = squared_norm(e2);
      if (!(l1 > 0 && l2 > 0)) return true;
      const double d = dot(e1, e2);
      if (d > 0 && d * d > cos_floor * cos_floor * l1 * l2) return true;
    }
    return false;
  }
  void close_over(size_t f) {
    for (int32_t v : faces_[f]) touched_.push_back(v);
  }
  bool near_touched(size_t f) const {
    auto hit = [&](size_t g) {
      const Face& t = faces_[g];
      return held_[static_cast<size_t>(t[0])] == 1 || held_[static_cast<size_t>(t[1])] == 1 ||
             held_[static_cast<size_t>(t[2])] == 1;
    };
    if (hit(f)) return true;
    for (int32_t g : neighbours_[f])
      if (g >= 0 && hit(static_cast<size_t>(g))) return true;
    return false;
  }

  const std::vector<Face>& faces_;
  std::vector<std::array<int32_t, 3>> neighbours_;
  std::vector<Vec3> normals_;
  std::vector<bool> exempt_;
  std::vector<double> cos_floor_;  // cos of each face's angle floor
  std::vector<uint8_t> held_;
  std::vector<int32_t> touched_;
};

}  // namespace

const char* fit_termination_name(FitTermination t) {
  switch (t) {
    case FitTermination::kConverged:
      return "converged";
    case FitTermination::kIterationLimit:
      return "iteration_limit";
    case FitTermination::kTimeLimit:
      return "time_limit";
    case FitTermination::kCancelled:
      return "cancelled";
  }
  return "?";
}

PointCloud scan_from_mesh(const TriangleMesh& scan_mesh) {
  PointCloud cloud;
  cloud.positions = scan_mesh.positions;
  cloud.normals.resize(cloud.positions.size());
  vertex_normals(scan_mesh.faces, scan_mesh.positions, cloud.normals);
  cloud.colors = scan_mesh.colors;
  return cloud;
}

StatusOr<FitResult> fit(const TriangleMesh& model, const PointCloud& scan,
                        const FitSettings& settings, const StageControl& control) {
  const auto t0 = Clock::now();
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  if (model.positions.empty() || model.faces.empty()) {
    return absl::InvalidArgumentError("fit: the model mesh is empty");
  }
  if (scan.positions.empty()) return absl::InvalidArgumentError("fit: the scan has no points");
  if (scan.has_normals() && scan.normals.size() != scan.positions.size()) {
    return absl::InvalidArgumentError("fit: the scan has " + std::to_string(scan.normals.size()) +
                                      " normals for " + std::to_string(scan.positions.size()) +
                                      " points");
  }
  if (scan.positions.size() > std::numeric_limits<uint32_t>::max() / 2) {
    return absl::InvalidArgumentError("fit: the scan has too many points");
  }
  for (size_t j = 0; j < scan.positions.size(); ++j) {
    if (!is_finite(scan.positions[j])) {
      return absl::InvalidArgumentError("fit: scan point " + std::to_string(j) + " is not finite");
    }
  }
  for (size_t i = 0; i < model.positions.size(); ++i) {
    if (!is_finite(model.positions[i])) {
      return absl::InvalidArgumentError("fit: model vertex " + std::to_string(i) +
                                        " is not finite");
    }
  }
  const bool constrained = settings.mode != FitMode::kIcp;
  SCANRIG_ASSIGN_OR_RETURN(ShapeModel shape, ShapeModel::build(model));

  FitResult result;
  FitReport& report = result.report;
  report.mode = settings.mode;
  report.scan_points = static_cast<int>(scan.positions.size());
  report.faces_with_substitute_frame = shape.stats().faces_with_substitute_frame;
  report.faces_without_frame = shape.stats().faces_without_frame;

  // Level 0: the full scan.
  std::vector<IndexedLevel> levels(1);
  {
    auto full = std::make_unique<ScanLevel>();
    const size_t n = scan.positions.size();
    full->xyz.resize(3 * n);
    full->normal.assign(3 * n, 0.f);
    full->weight.assign(n, 1.f);
    for (size_t j = 0; j < n; ++j) {
      for (int c = 0; c < 3; ++c) {
        full->xyz[3 * j + static_cast<size_t>(c)] = static_cast<float>(scan.positions[j][c]);
        if (scan.has_normals()) {
          full->normal[3 * j + static_cast<size_t>(c)] = static_cast<float>(scan.normals[j][c]);
        }
      }
    }
    levels[0].level = std::move(full);
    build_tree(levels[0]);
    if (!scan.has_normals() && scan.positions.size() >= 3) estimate_normals(levels[0]);
    levels[0].level->spacing_m = estimate_spacing(levels[0]);
  }
  const bool use_normals = scan.has_normals() || scan.positions.size() >= 3;
  const double spacing0 = levels[0].level->spacing_m;
  report.scan_spacing_m = spacing0;

  std::vector<Vec3> x = model.positions;
  report.initial_distances = vertex_distances(levels[0], x);

  // Temperatures.
  const bool rpm = settings.mode == FitMode::kRpm;
  double t_init = settings.initial_temperature_m2;
  if (t_init == 0) {
    t_init = std::min(report.initial_distances.max_m * report.initial_distances.max_m,
                      settings.max_initial_temperature_m2);
  }
  const double t_final = settings.final_temperature_m2;
  t_init = std::max(t_init, t_final);
  report.initial_temperature_m2 = rpm ? t_init : t_final;

  // Coarse levels: voxel sizes spacing0 * 2^l up to what sqrt(T_init) asks for.
  constexpr double kLevelSpacingPerSqrtT = 1.25;
  constexpr size_t kCoverageMaxPointsPerVertex = 2;  // k = 8 candidates then span ~2 sqrt(T)
  if (rpm && settings.coarse_to_fine && spacing0 > 0) {
    Vec3 origin = levels[0].level->point(0);
    for (size_t j = 0; j < levels[0].level->size(); ++j) {
      const Vec3 p = levels[0].level->point(j);
      origin = {std::min(origin.x, p.x), std::min(origin.y, p.y), std::min(origin.z, p.z)};
    }
    origin = origin - Vec3{1e-3, 1e-3, 1e-3};
    double voxel = 2 * spacing0;
    while (voxel <= kLevelSpacingPerSqrtT * std::sqrt(t_init) &&
           levels.back().level->size() > x.size()) {
      IndexedLevel next;
      next.level = coarsen(*levels.back().level, voxel, origin);
      if (next.level->size() < 16) break;
      build_tree(next);
      levels.push_back(std::move(next));
      voxel *= 2;
    }
  }
  report.scan_levels = static_cast<int>(levels.size());
  auto level_for = [&](double t) -> const IndexedLevel* {
    const IndexedLevel* best = &levels[0];
    for (const IndexedLevel& l : levels)
      if (l.level->spacing_m <= kLevelSpacingPerSqrtT * std::sqrt(t)) best = &l;
    return best;
  };
  report.setup_seconds = seconds_since(t0);

  Matcher matcher(x.size(), rpm ? settings.k_nearest : 1, settings.threads);
  std::vector<Vec3> vn(x.size()), data_f(x.size()), target(x.size()), x_old;
  std::unique_ptr<FoldGuard> guard;
  if (settings.fold_guard && settings.mode != FitMode::kIcp)
    guard = std::make_unique<FoldGuard>(model.faces, x, settings.min_angle_fraction,
                                        settings.reference_min_angle_deg * std::numbers::pi / 180);
  const double lambda0 = constrained ? settings.lambda : 0.0;
  const double dt = settings.step_size;
  // Steps are clamped to a quarter of the mean edge length: one vertex can then not jump across
  // its neighbours in one step (a fold), whatever a far candidate or a skewed frame asks for.
  double mean_edge = 0;
  for (const Face& f : model.faces)
    for (int k = 0; k < 3; ++k)
      mean_edge += distance(x[static_cast<size_t>(f[k])], x[static_cast<size_t>(f[(k + 1) % 3])]);
  mean_edge /= 3.0 * static_cast<double>(model.faces.size());
  const double max_step = 0.25 * mean_edge;
  const double log_span = std::log(t_init / t_final);

  // One explicit Euler step (Eq. 18 plus the shape force) of every vertex, clamped, then the
  // fold guard; returns the largest step taken, m.
  auto euler_step = [&](const std::vector<Vec3>& data_force, double lambda) {
    if (lambda > 0) shape.mean_prediction(x, target);
    x_old = x;
    for (size_t i = 0; i < x.size(); ++i) {
      Vec3 f = data_force[i];
      if (lambda > 0) f += lambda * (target[i] - x[i]);
      Vec3 step = dt * f;
      const double len2 = squared_norm(step);
      if (len2 > max_step * max_step) step *= max_step / std::sqrt(len2);
      x[i] += step;
    }
    if (guard) report.guarded_vertex_steps += guard->repair(x_old, x);
    double largest = 0;
    for (size_t i = 0; i < x.size(); ++i)
      largest = std::max(largest, squared_norm(x[i] - x_old[i]));
    return std::sqrt(largest);
  };

  report.termination = FitTermination::kConverged;
  bool stop = false;
  double t = rpm ? t_init : t_final;
  const IndexedLevel* current = nullptr;
  while (!stop) {
    const IndexedLevel* level = rpm ? level_for(t) : &levels[0];
    if (level != current) {
      matcher.set_level(level);
      current = level;
    }
    FitTemperatureReport tr;
    tr.temperature_m2 = t;
    tr.scan_spacing_m = level->level->spacing_m;
    const double region = std::sqrt(t);
    // Lambda schedule: the full weight at T_init (a rigid, smooth model while the matches are
    // fuzzy), decreasing with log T to final_lambda_fraction x at T_final (the data force then
    // pulls the detail in). ICP modes use their one weight.
    const double anneal_pos =
        rpm && log_span > 0 ? std::clamp(std::log(t / t_final) / log_span, 0.0, 1.0) : 1.0;
    const double lambda =
        lambda0 * (settings.final_lambda_fraction +
                   (1 - settings.final_lambda_fraction) * (rpm ? anneal_pos : 1.0));
    const double slack_d =
        settings.slack_distance_factor * std::max(region, level->level->spacing_m);
    const int limit = rpm ? settings.max_iterations_per_temperature : settings.max_iterations;
    for (int it = 0; it < limit; ++it) {
      if (control.cancelled()) {
        report.termination = FitTermination::kCancelled;
        stop = true;
        break;
      }
      if (settings.time_limit_s > 0 && seconds_since(t0) > settings.time_limit_s) {
        report.termination = FitTermination::kTimeLimit;
        stop = true;
        break;
      }
      if (report.iterations >= settings.max_iterations) {
        report.termination = FitTermination::kIterationLimit;
        stop = true;
        break;
      }
      vertex_normals(model.faces, x, vn);
      matcher.update_candidates(x, vn, settings.min_normal_dot, use_normals);
      if (rpm && settings.coverage &&
          level->level->size() <= kCoverageMaxPointsPerVertex * x.size()) {
        matcher.add_reverse_candidates(x, vn, settings.min_normal_dot, use_normals);
      }
      if (rpm) {
        tr.entropy_term_m2 =
            matcher.rpm_weights(t, slack_d * slack_d, settings.sinkhorn_iterations);
      } else {
        matcher.nearest_weights();
      }
      // Point-to-plane once the matching region is finer than the scan's sample spacing.
      const double tangential =
          use_normals && region < level->level->spacing_m ? settings.tangential_weight : 1.0;
      tr.data_energy_m2 = matcher.data_force(x, data_f, tangential);
      const double largest = euler_step(data_f, lambda);
      ++report.iterations;
      ++tr.iterations;
      tr.largest_step_m = largest;
      // A step at the clamp is still travelling, however small against sqrt(T).
      if (largest <= settings.convergence_fraction * region && largest < 0.5 * max_step) {
        tr.converged = true;
        break;
      }
    }
    tr.matched_fraction = matcher.matched_fraction();
    tr.shape_energy_m2 = lambda > 0 ? lambda * shape.energy(x) : 0;
    report.temperatures.push_back(tr);
    report.final_temperature_m2 = t;
    if (!stop && !tr.converged && !rpm) report.termination = FitTermination::kIterationLimit;
    if (rpm && !stop && !tr.converged && t <= t_final)
      report.termination = FitTermination::kIterationLimit;
    char msg[96];
    std::snprintf(msg, sizeof msg, "T = %.3g m^2, %d iterations, step %.3g m", t, tr.iterations,
                  tr.largest_step_m);
    control.report(
        "fit", rpm && log_span > 0 ? std::clamp(std::log(t_init / t) / log_span, 0.0, 1.0) : 1.0,
        msg);
    if (!rpm || t <= t_final * (1 + 1e-12)) break;
    t = std::max(t * settings.annealing_rate, t_final);
  }

  // Surface refinement (RPM only: the ICP baselines of Fig. 7 stay as the paper has them).
  if (rpm && !stop && settings.surface_refine_iterations > 0) {
    // About 7-28 points per face: the finest existing level with spacing <= mean edge / 4, or
    // a voxel average of the full scan at that spacing.
    const double want = 0.25 * mean_edge;
    const ScanLevel* refine_level = nullptr;
    std::unique_ptr<ScanLevel> own_level;
    for (const IndexedLevel& l : levels)
      if (l.level->spacing_m <= want) refine_level = l.level.get();
    if (refine_level == nullptr || refine_level->spacing_m < 0.5 * want) {
      if (spacing0 < 0.5 * want) {
        Vec3 origin = levels[0].level->point(0);
        for (size_t j = 0; j < levels[0].level->size(); ++j) {
          const Vec3 p = levels[0].level->point(j);
          origin = {std::min(origin.x, p.x), std::min(origin.y, p.y), std::min(origin.z, p.z)};
        }
        own_level = coarsen(*levels[0].level, want, origin - Vec3{1e-3, 1e-3, 1e-3});
        refine_level = own_level.get();
      } else {
        refine_level = levels[0].level.get();
      }
    }
    const double max_distance =
        settings.slack_distance_factor * std::max(std::sqrt(t_final), spacing0);
    const auto refine_t0 = Clock::now();
    SurfaceRefiner refiner(model.faces, x.size(), *refine_level, max_distance, use_normals,
                           settings.threads);
    const double lambda = lambda0 * settings.final_lambda_fraction;
    std::vector<Vec3> residual_step;
    for (int it = 0; it < settings.surface_refine_iterations; ++it) {
      if (control.cancelled()) {
        report.termination = FitTermination::kCancelled;
        break;
      }
      if (settings.time_limit_s > 0 && seconds_since(t0) > settings.time_limit_s) {
        report.termination = FitTermination::kTimeLimit;
        break;
      }
      const auto [rms, points] = refiner.residual_steps(x, residual_step);
      if (it == 0) report.surface_refine_rms_before_m = rms;
      report.surface_refine_rms_after_m = rms;
      report.surface_refine_points = points;
      const double largest = euler_step(residual_step, lambda);
      ++report.surface_refine_iterations;
      ++report.iterations;
      if (largest <= settings.convergence_fraction * std::sqrt(t_final)) break;
    }
    report.surface_refine_seconds = seconds_since(refine_t0);
    spdlog::debug(
        "surface refinement: {} iterations over {} of {} scan points (level spacing {:.2f} mm), "
        "residual RMS {:.3f} -> {:.3f} mm, {:.3f} s",
        report.surface_refine_iterations, report.surface_refine_points, refine_level->size(),
        1e3 * refine_level->spacing_m, 1e3 * report.surface_refine_rms_before_m,
        1e3 * report.surface_refine_rms_after_m, report.surface_refine_seconds);
  }

  report.matched_fraction =
      report.temperatures.empty() ? 0 : report.temperatures.back().matched_fraction;
  report.final_distances = vertex_distances(levels[0], x);
  result.mesh = model;
  result.mesh.positions = x;
  result.mesh.normals.resize(x.size());
  vertex_normals(model.faces, x, result.mesh.normals);
  report.input_quality = measure_mesh_quality(model, model);
  report.output_quality = measure_mesh_quality(result.mesh, model);
  if (report.final_distances.mean_m > settings.poor_fit_distance_m) {
    report.poor_fit = true;
    report.poor_fit_reason = "mean vertex-to-scan distance " +
                             std::to_string(report.final_distances.mean_m * 1000) + " mm exceeds " +
                             std::to_string(settings.poor_fit_distance_m * 1000) + " mm";
  } else if (report.matched_fraction < 0.5) {
    report.poor_fit = true;
    report.poor_fit_reason = "only " + std::to_string(report.matched_fraction * 100) +
                             " % of the vertices matched the scan";
  }
  report.message = std::string(fit_mode_name(settings.mode)) + " fit " +
                   fit_termination_name(report.termination) + " after " +
                   std::to_string(report.iterations) + " iterations" +
                   (report.poor_fit ? "; poor fit: " + report.poor_fit_reason : "");
  report.total_seconds = seconds_since(t0);
  spdlog::debug("{} ({:.3f} s)", report.message, report.total_seconds);
  return result;
}

}  // namespace scanrig
