#include "fit/matcher.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace scanrig::fit_detail {

Matcher::Matcher(size_t vertices, int k, int threads)
    : k_(static_cast<size_t>(k)),
      kq_(2 * static_cast<size_t>(k)),
      stride_(k_ + kReverseSlots),
      threads_(threads),
      raw_idx_(vertices * kq_),
      raw_points_(6 * vertices * kq_),
      raw_count_(vertices, 0),
      query_pos_(vertices),
      query_radius_(vertices, 0),
      cand_(vertices * stride_),
      m_(vertices * stride_),
      count_(vertices, 0),
      slack_(vertices, 1) {}

void Matcher::set_level(const IndexedLevel* level) {
  level_ = level;
  std::fill(raw_count_.begin(), raw_count_.end(), 0);  // invalidate the caches
  column_.assign(level->level->size(), 0.0);
}

void Matcher::update_candidates(const std::vector<Vec3>& x, const std::vector<Vec3>& vn,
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
          for (size_t a = 0; a < found; ++a) {
            const size_t j = raw_idx_[i * kq_ + a];
            float* to = &raw_points_[6 * (i * kq_ + a)];
            std::copy_n(&s.xyz[3 * j], 3, to);
            std::copy_n(&s.normal[3 * j], 3, to + 3);
          }
          query_pos_[i] = x[i];
          query_radius_[i] = (found == kq_ && found < s.size())
                                 ? std::sqrt(static_cast<double>(dist[found - 1]))
                                 : std::numeric_limits<double>::infinity();
        }
        size_t kept = 0;
        for (size_t a = 0; a < raw_count_[i]; ++a) {
          const float* p = &raw_points_[6 * (i * kq_ + a)];
          if (use_normals && dot(Vec3{p[3], p[4], p[5]}, vn[i]) <= min_normal_dot) continue;
          tmp[kept++] = {squared_norm(Vec3{p[0], p[1], p[2]} - x[i]), raw_idx_[i * kq_ + a]};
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

void Matcher::add_reverse_candidates(const std::vector<Vec3>& x, const std::vector<Vec3>& vn,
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

void Matcher::nearest_weights() {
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

void Matcher::rpm_weights(double temperature, double slack_distance2, int sweeps) {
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
      for (size_t a = 0; a < count_[i]; ++a) column_[cand_[i * stride_ + a]] += m_[i * stride_ + a];
    for (size_t i = 0; i < n; ++i)
      for (size_t a = 0; a < count_[i]; ++a) {
        const double cs = column_[cand_[i * stride_ + a]];
        if (cs > 1) m_[i * stride_ + a] /= cs;
      }
    for (size_t i = 0; i < n; ++i)
      for (size_t a = 0; a < count_[i]; ++a) column_[cand_[i * stride_ + a]] = 0;
  }
  normalise_rows();
}

double Matcher::entropy_term(double temperature) const {
  double entropy = 0;
  for (size_t i = 0; i < count_.size(); ++i)
    for (size_t a = 0; a < count_[i]; ++a) {
      const double m = m_[i * stride_ + a];
      if (m > 0) entropy += m * (std::log(m) - 1);
    }
  return temperature * entropy;
}

double Matcher::data_force(const std::vector<Vec3>& x, std::vector<Vec3>& force,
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

double Matcher::matched_fraction() const {
  double sum = 0;
  for (double s : slack_) sum += 1 - s;
  return slack_.empty() ? 0 : sum / static_cast<double>(slack_.size());
}

void Matcher::normalise_rows() {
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

}  // namespace scanrig::fit_detail
