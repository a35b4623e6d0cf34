#include "fit/scan_levels.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <utility>

namespace scanrig::fit_detail {

void build_tree(IndexedLevel& l) {
  l.tree = std::make_unique<KdTree>(3, *l.level, nanoflann::KDTreeSingleIndexAdaptorParams(16));
}

IndexedLevel full_level(const PointCloud& scan) {
  IndexedLevel level0;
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
  level0.level = std::move(full);
  build_tree(level0);
  if (!scan.has_normals() && scan.positions.size() >= 3) estimate_normals(level0);
  level0.level->spacing_m = estimate_spacing(level0);
  return level0;
}

void add_coarse_levels(std::vector<IndexedLevel>& levels, double t_init_m2, size_t vertex_count,
                       int threads) {
  const Vec3 origin = voxel_origin(*levels[0].level);
  const size_t first = levels.size();
  double voxel = 2 * levels[0].level->spacing_m;
  while (voxel <= kLevelSpacingPerSqrtT * std::sqrt(t_init_m2) &&
         levels.back().level->size() > vertex_count) {
    IndexedLevel next;
    next.level = coarsen(*levels.back().level, voxel, origin);
    if (next.level->size() < 16) break;
    levels.push_back(std::move(next));
    voxel *= 2;
  }
  // A level is coarsened from the previous one's points, not its tree: the trees are built
  // afterwards, side by side.
  parallel_chunks(static_cast<int64_t>(levels.size() - first), threads,
                  [&](int64_t c) { build_tree(levels[first + static_cast<size_t>(c)]); });
}

const IndexedLevel* level_for(const std::vector<IndexedLevel>& levels, double t_m2) {
  const IndexedLevel* best = &levels[0];
  for (const IndexedLevel& l : levels)
    if (l.level->spacing_m <= kLevelSpacingPerSqrtT * std::sqrt(t_m2)) best = &l;
  return best;
}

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

Vec3 voxel_origin(const ScanLevel& level) {
  Vec3 origin = level.point(0);
  for (size_t j = 0; j < level.size(); ++j) {
    const Vec3 p = level.point(j);
    origin = {std::min(origin.x, p.x), std::min(origin.y, p.y), std::min(origin.z, p.z)};
  }
  return origin - Vec3{1e-3, 1e-3, 1e-3};
}

namespace {

// Sorts (key, index) pairs whose indices are 0, 1, 2... in order: a stable byte-wise radix sort
// of the keys, skipping the bytes every key shares, so equal keys keep their index order and
// the result is std::sort's on the pairs (a third of its time on a 70k-point scan).
void sort_keyed(std::vector<std::pair<uint64_t, uint32_t>>& keyed) {
  uint64_t all_or = 0, all_and = ~uint64_t{0};
  for (const auto& k : keyed) {
    all_or |= k.first;
    all_and &= k.first;
  }
  std::vector<std::pair<uint64_t, uint32_t>> other(keyed.size());
  for (int shift = 0; shift < 64; shift += 8) {
    if (((all_or ^ all_and) >> shift & 0xFF) == 0) continue;  // one value of this byte
    size_t count[257] = {};
    for (const auto& k : keyed) ++count[(k.first >> shift & 0xFF) + 1];
    for (int b = 0; b < 256; ++b) count[b + 1] += count[b];
    for (const auto& k : keyed) other[count[k.first >> shift & 0xFF]++] = k;
    keyed.swap(other);
  }
}

}  // namespace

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
  sort_keyed(keyed);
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

}  // namespace scanrig::fit_detail
