#include "metrics/surface_distance.h"

#include <spdlog/spdlog.h>

#include <time.h>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <thread>

#include "core/parallel.h"
#include "core/stopwatch.h"
#include "mesh/regions.h"
#include "mesh/topology.h"
#include "mesh/validate.h"
#include "metrics/closest_point_index.h"

namespace scanrig {
namespace {

// CPU time of the calling thread: on a shared machine wall time says little about the cost.
double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

uint64_t splitmix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// Small, fast generator (xorshift64*), one per triangle so that results do not depend on the
// thread count or the order in which chunks run.
struct Rng {
  uint64_t s;
  explicit Rng(uint64_t seed) : s(splitmix64(seed) | 1) {}
  double uniform() {
    s ^= s >> 12;
    s ^= s << 25;
    s ^= s >> 27;
    return static_cast<double>((s * 2685821657736338717ULL) >> 11) * 0x1.0p-53;
  }
};

double face_area(const TriangleMesh& m, int32_t f) {
  const Face& t = m.faces[f];
  return 0.5 *
         norm(cross(m.positions[t[1]] - m.positions[t[0]], m.positions[t[2]] - m.positions[t[0]]));
}

std::vector<double> area_prefix_sums(const TriangleMesh& mesh) {
  std::vector<double> cumulative(mesh.faces.size() + 1, 0.0);
  for (int32_t f = 0; f < mesh.face_count(); ++f) {
    cumulative[f + 1] = cumulative[f] + face_area(mesh, f);
  }
  return cumulative;
}

// Systematic allocation of `count` samples over the triangles: triangle f gets
// floor(count * C_{f+1} / A + u) - floor(count * C_f / A + u) for one random offset u, i.e. its
// area share rounded up or down, which stratifies the estimate over the surface.
struct SampleAllocation {
  const std::vector<double>* cumulative = nullptr;  // size F + 1, prefix sums of areas
  double total = 0;
  int64_t count = 0;
  double offset = 0;
  int64_t first(int32_t f) const {
    if (total <= 0) return 0;
    return static_cast<int64_t>(
        std::floor(static_cast<double>(count) * (*cumulative)[f] / total + offset));
  }
  int64_t samples_of(int32_t f) const { return first(f + 1) - first(f); }
};

SampleAllocation allocate(const std::vector<double>& cumulative, int64_t count, uint64_t seed) {
  SampleAllocation a;
  a.cumulative = &cumulative;
  a.total = cumulative.back();
  a.count = count;
  a.offset = Rng(seed ^ 0x5bd1e995ULL).uniform();
  return a;
}

template <class Fn>
void for_samples_of_face(const TriangleMesh& mesh, const SampleAllocation& alloc, int32_t f,
                         uint64_t seed, Fn&& fn) {
  const int64_t n = alloc.samples_of(f);
  if (n <= 0) return;
  Rng rng(seed * 0x100000001b3ULL + static_cast<uint64_t>(f));
  const Face& t = mesh.faces[f];
  const Vec3 a = mesh.positions[t[0]], b = mesh.positions[t[1]], c = mesh.positions[t[2]];
  for (int64_t i = 0; i < n; ++i) {
    // Uniform on the triangle: sqrt warp of the unit square.
    const double r1 = std::sqrt(rng.uniform()), r2 = rng.uniform();
    fn(Vec3((1 - r1) * a + (r1 * (1 - r2)) * b + (r1 * r2) * c));
  }
}

int resolve_threads(int requested) {
  if (requested > 0) return requested;
  return std::max(1u, std::thread::hardware_concurrency());
}

// What the samples of one round add up to. Every statistic of the distance reports is a sum
// over the same samples (add one field here and in add/merge for another, e.g. a share within
// a tolerance), so chunks, threads and rounds merge in a fixed order and stay deterministic.
//
// The spread is the successive-difference estimator of systematic sampling (Wolter,
// "Introduction to Variance Estimation", 2nd ed., section 8.2.2): the samples come in face
// order, neighbours in that order are neighbours on the surface, and half the mean squared
// difference of consecutive samples estimates the variance that stratification leaves. The
// i.i.d. variance would count the spread between distant regions too, which the systematic
// allocation removes (it is 5-50 times larger on a reconstructed level). Jumps in the order
// only add to the differences, so the estimate errs on the wide side.
struct SampleStats {
  double sum = 0, sum_sq = 0, max = 0;
  int64_t n = 0, within_1mm = 0, within_5mm = 0;
  double diff_sq = 0,
         diff_sq_of_sq = 0;  // sums over consecutive pairs of (d - d')^2, (d^2 - d'^2)^2
  int64_t pairs = 0;
  double last = -1;  // the previous sample of this chunk (-1: none yet)
  double cpu_seconds = 0;
  void add(double d) {
    const double d2 = d * d;
    sum += d;
    sum_sq += d2;
    max = std::max(max, d);
    ++n;
    within_1mm += d <= 1e-3;
    within_5mm += d <= 5e-3;
    if (last >= 0) {
      diff_sq += (d - last) * (d - last);
      diff_sq_of_sq += (d2 - last * last) * (d2 - last * last);
      ++pairs;
    }
    last = d;
  }
  // Appends a later chunk (the pair across the chunk boundary is not counted).
  void merge(const SampleStats& o) {
    sum += o.sum;
    sum_sq += o.sum_sq;
    max = std::max(max, o.max);
    n += o.n;
    within_1mm += o.within_1mm;
    within_5mm += o.within_5mm;
    diff_sq += o.diff_sq;
    diff_sq_of_sq += o.diff_sq_of_sq;
    pairs += o.pairs;
    cpu_seconds += o.cpu_seconds;
  }
};

// The rounds of one direction together: their samples pooled, their independent errors added.
struct Estimate {
  SampleStats pooled;
  double n2_var_mean = 0, n2_var_mean_sq = 0;  // sums over rounds of n_r^2 Var(round's mean)
  void add_round(const SampleStats& r) {
    pooled.merge(r);
    if (r.pairs > 0) {
      const double nr = static_cast<double>(r.n);
      n2_var_mean += nr * r.diff_sq / (2.0 * static_cast<double>(r.pairs));
      n2_var_mean_sq += nr * r.diff_sq_of_sq / (2.0 * static_cast<double>(r.pairs));
    } else {
      n2_var_mean = n2_var_mean_sq = std::numeric_limits<double>::infinity();
    }
  }
  double n() const { return static_cast<double>(pooled.n); }
  double mean() const { return pooled.n > 0 ? pooled.sum / n() : 0; }
  double mean_sq() const { return pooled.n > 0 ? pooled.sum_sq / n() : 0; }
  // Half-width of the CLT interval of the mean: z standard errors.
  double mean_bound(double z) const {
    return pooled.n > 1 ? z * std::sqrt(n2_var_mean) / n()
                        : std::numeric_limits<double>::infinity();
  }
  // The RMS's interval from that of the mean square (sqrt is monotone); the lower side, which
  // is the wider one.
  double rms_bound(double z) const {
    if (pooled.n < 2) return std::numeric_limits<double>::infinity();
    const double m2 = mean_sq();
    const double half = z * std::sqrt(n2_var_mean_sq) / n();
    return std::sqrt(m2) - std::sqrt(std::max(0.0, m2 - half));
  }
  DirectionalDistance distance(double area_m2, double z) const {
    DirectionalDistance out;
    out.samples = pooled.n;
    out.area_m2 = area_m2;
    if (pooled.n > 0) {
      out.mean_m = mean();
      out.rms_m = std::sqrt(mean_sq());
      out.max_m = pooled.max;
      out.mean_bound_m = mean_bound(z);
      out.rms_bound_m = rms_bound(z);
      out.within_1mm_fraction = static_cast<double>(pooled.within_1mm) / n();
      out.within_5mm_fraction = static_cast<double>(pooled.within_5mm) / n();
    }
    return out;
  }
};

// One round's statistics, over all samples, over those whose closest point is not on S_to's
// boundary (when S_to's boundary is given) and per region label of S_from (if labelled).
struct RoundStats {
  SampleStats all;
  SampleStats observed;
  std::vector<SampleStats> by_region;
};

// Per face, which of its features lie on the mesh's boundary: bit k for its edge from corner k
// to corner k + 1 when no other face has that edge, bit 3 + k for corner k on any boundary
// edge. Empty when the mesh is closed.
std::vector<uint8_t> boundary_features(const TriangleMesh& mesh) {
  const EdgeTopology topology = build_edge_topology(mesh);
  const std::vector<int32_t> boundary = boundary_edges(topology);
  if (boundary.empty()) return {};
  std::vector<uint8_t> boundary_vertex(mesh.positions.size(), 0);
  std::vector<uint8_t> features(mesh.faces.size(), 0);
  for (const int32_t e : boundary) {
    const int32_t h = topology.edge_halfedges[topology.edge_offsets[e]];  // its one half-edge
    features[h / 3] |= static_cast<uint8_t>(1u << (h % 3));
    boundary_vertex[topology.edges[e][0]] = boundary_vertex[topology.edges[e][1]] = 1;
  }
  for (int32_t f = 0; f < mesh.face_count(); ++f) {
    for (int k = 0; k < 3; ++k) {
      if (boundary_vertex[mesh.faces[f][k]]) features[f] |= static_cast<uint8_t>(8u << k);
    }
  }
  return features;
}

// Whether a closest point (barycentrics in its face, with that face's boundary_features) is on
// the boundary. closest_on_triangle returns exact zeros and ones for edge and corner points.
bool on_boundary(uint8_t features, Vec3 barycentric) {
  if (features == 0) return false;
  for (int k = 0; k < 3; ++k) {
    if ((features & (8u << k)) && barycentric[k] == 1.0) return true;            // corner k
    if ((features & (1u << k)) && barycentric[(k + 2) % 3] == 0.0) return true;  // edge k, k+1
  }
  return false;
}

// Per-face labels of S_from, and its distances per label (computed from the same samples).
struct RegionSplit {
  const std::vector<int32_t>* face_region = nullptr;
  std::vector<DirectionalDistance> distances;  // by label
  std::vector<double> area_m2;                 // by label
};

// One stratified round of `count` samples on `from` against `to`; `face_region` (optional)
// labels the faces of `from`, `to_boundary` (optional, boundary_features) those of `to`.
StatusOr<RoundStats> sample_round(const TriangleMesh& from, const std::vector<double>& areas,
                                  const ClosestPointIndex& to, int64_t count, uint64_t seed,
                                  int threads, const StageControl& control,
                                  const std::vector<int32_t>* face_region,
                                  const std::vector<uint8_t>* to_boundary) {
  const SampleAllocation alloc = allocate(areas, count, seed);
  constexpr int32_t kChunk = 2048;
  constexpr size_t kMaxCandidates = 64;
  // A shared candidate list costs about two queries: worth it for a few samples per triangle.
  constexpr int64_t kMinSamplesForList = 3;
  const int64_t chunks = (from.face_count() + kChunk - 1) / kChunk;
  std::vector<SampleStats> partial(chunks), partial_observed(chunks);
  const size_t region_count = face_region ? kSurfaceRegionCount : 0;
  std::vector<SampleStats> partial_regions(chunks * region_count);
  std::atomic<bool> stopped{false};
  parallel_chunks(chunks, threads, [&](int64_t c) {
    if (stopped || control.cancelled()) {
      stopped = true;
      return;
    }
    SampleStats acc, observed;
    const double cpu0 = thread_cpu_seconds();
    int32_t hint = -1;
    std::vector<std::pair<double, int32_t>> candidates;
    SampleStats* region_acc = nullptr;
    auto add = [&](const SurfaceHit& hit) {
      const double d = hit.distance_m;
      acc.add(d);
      if (region_acc) region_acc->add(d);
      if (to_boundary && !on_boundary((*to_boundary)[hit.face], hit.barycentric)) {
        observed.add(d);
      }
    };
    const int32_t end =
        static_cast<int32_t>(std::min<int64_t>(from.face_count(), (c + 1) * kChunk));
    for (int32_t f = static_cast<int32_t>(c * kChunk); f < end; ++f) {
      const int64_t n = alloc.samples_of(f);
      if (n <= 0) continue;
      if (face_region) region_acc = &partial_regions[c * region_count + (*face_region)[f]];
      bool listed = false;
      Vec3 centre;
      if (n >= kMinSamplesForList) {
        // All samples of one triangle share a candidate list: with centroid c and circumradius
        // r (about c), a sample s has |s - c| <= r, so its closest face lies within
        // D(c) + 2r of c, and dist(s, t) >= dist(c, t) - |s - c| prunes the sorted list.
        const Face& t = from.faces[f];
        const Vec3 x0 = from.positions[t[0]], x1 = from.positions[t[1]], x2 = from.positions[t[2]];
        centre = (x0 + x1 + x2) / 3.0;
        const double r = std::sqrt(std::max(
            {squared_norm(x0 - centre), squared_norm(x1 - centre), squared_norm(x2 - centre)}));
        const SurfaceHit at_centre =
            to.closest(centre, std::numeric_limits<double>::infinity(), hint);
        hint = at_centre.face;
        listed = to.faces_within(centre, at_centre.distance_m + 2 * r, kMaxCandidates, &candidates);
      }
      for_samples_of_face(from, alloc, f, seed, [&](Vec3 p) {
        if (!listed) {
          const SurfaceHit hit = to.closest(p, std::numeric_limits<double>::infinity(), hint);
          hint = hit.face;
          add(hit);
          return;
        }
        add(to.closest_among(p, centre, candidates));
      });
    }
    acc.cpu_seconds = thread_cpu_seconds() - cpu0;
    partial[c] = acc;
    partial_observed[c] = observed;
  });
  if (stopped) return absl::CancelledError("evaluate: cancelled");
  RoundStats total;
  total.by_region.resize(region_count);
  for (int64_t c = 0; c < chunks; ++c) {  // in chunk order: deterministic
    total.all.merge(partial[c]);
    total.observed.merge(partial_observed[c]);
    for (size_t r = 0; r < region_count; ++r) {
      total.by_region[r].merge(partial_regions[c * region_count + r]);
    }
  }
  return total;
}

// The seed of round r: round 0 keeps the seed itself, so a fixed count gives the same samples
// as before sequential sampling existed.
uint64_t round_seed(uint64_t seed, int round) {
  return round == 0 ? seed : splitmix64(seed ^ (0xa0761d6478bd642fULL * round));
}

StatusOr<DirectionalDistance> one_direction(
    const TriangleMesh& from, const std::vector<double>& areas, const ClosestPointIndex& to,
    int64_t fixed_count, const MetricSettings& settings, uint64_t seed, int threads,
    const StageControl& control, double* cpu_seconds, RegionSplit* regions = nullptr,
    const std::vector<uint8_t>* to_boundary = nullptr, DirectionalDistance* observed = nullptr) {
  if (!(areas.back() > 0)) {
    return absl::InvalidArgumentError("evaluate: a mesh has zero surface area");
  }
  const double z = settings.confidence_z;
  Estimate total, seen;
  const std::vector<int32_t>* face_region = regions ? regions->face_region : nullptr;
  std::vector<Estimate> by_region(face_region ? kSurfaceRegionCount : 0);
  int rounds = 0;
  int64_t next =
      fixed_count > 0 ? fixed_count : std::min(settings.initial_samples, settings.max_samples);
  for (int round = 0; next > 0; ++round) {
    SCANRIG_ASSIGN_OR_RETURN(const RoundStats s,
                             sample_round(from, areas, to, next, round_seed(seed, round), threads,
                                          control, face_region, to_boundary));
    total.add_round(s.all);
    seen.add_round(to_boundary ? s.observed : s.all);
    for (size_t r = 0; r < by_region.size(); ++r) by_region[r].add_round(s.by_region[r]);
    rounds = round + 1;
    if (fixed_count > 0 || total.pooled.n >= settings.max_samples) break;
    // How far each bound is from its target; the bound shrinks as 1 / sqrt(n).
    const double mean_target =
        std::max(settings.target_relative_error * total.mean(), settings.absolute_error_floor_m);
    const double rms_target = std::max(settings.target_relative_error * std::sqrt(total.mean_sq()),
                                       settings.absolute_error_floor_m);
    const double ratio =
        std::max(total.mean_bound(z) / mean_target, total.rms_bound(z) / rms_target);
    if (ratio <= 1) break;
    // 10 % more than the estimate asks for, so the next round usually is the last.
    const double wanted = 1.1 * total.n() * ratio * ratio;
    // At most 3x the samples so far per round: a small first round sees the spread between
    // neighbouring triangles, a denser one also the smaller one within a triangle, so the
    // first estimate of the count needed is often too high.
    next = std::clamp<int64_t>(static_cast<int64_t>(std::ceil(wanted)) - total.pooled.n,
                               settings.initial_samples / 4,
                               std::min(3 * total.pooled.n, settings.max_samples - total.pooled.n));
  }
  *cpu_seconds += total.pooled.cpu_seconds;
  if (regions) {
    regions->area_m2.assign(by_region.size(), 0.0);
    for (int32_t f = 0; f < from.face_count(); ++f) {
      regions->area_m2[(*face_region)[f]] += areas[f + 1] - areas[f];
    }
    regions->distances.clear();
    for (size_t r = 0; r < by_region.size(); ++r) {
      regions->distances.push_back(by_region[r].distance(regions->area_m2[r], z));
      regions->distances.back().rounds = rounds;
    }
  }
  DirectionalDistance out = total.distance(areas.back(), z);
  out.rounds = rounds;
  if (total.pooled.n > 0) out.over_holes_fraction = 1.0 - seen.n() / total.n();
  if (observed) {
    *observed = seen.distance(areas.back() * (1.0 - out.over_holes_fraction), z);
    observed->rounds = rounds;
  }
  return out;
}

}  // namespace

std::vector<Vec3> sample_surface_uniform(const TriangleMesh& mesh, int64_t count, uint64_t seed,
                                         std::vector<int32_t>* faces) {
  std::vector<Vec3> out;
  if (count <= 0 || mesh.faces.empty()) return out;
  const std::vector<double> areas = area_prefix_sums(mesh);
  const SampleAllocation alloc = allocate(areas, count, seed);
  out.reserve(static_cast<size_t>(count));
  if (faces) faces->clear();
  for (int32_t f = 0; f < mesh.face_count(); ++f) {
    for_samples_of_face(mesh, alloc, f, seed, [&](Vec3 p) {
      out.push_back(p);
      if (faces) faces->push_back(f);
    });
  }
  return out;
}

struct SurfaceDistanceEvaluator::Impl {
  const TriangleMesh* s2 = nullptr;
  ClosestPointIndex index2;
  std::vector<double> areas2;
  std::optional<std::vector<int32_t>> labels2;  // S2's face regions, if labelled
  std::vector<uint8_t> boundary2;               // boundary_features(S2); empty if closed
  double build_seconds = 0;
};

SurfaceDistanceEvaluator::SurfaceDistanceEvaluator(std::unique_ptr<Impl> impl)
    : impl_(std::move(impl)) {}
SurfaceDistanceEvaluator::SurfaceDistanceEvaluator(SurfaceDistanceEvaluator&&) noexcept = default;
SurfaceDistanceEvaluator& SurfaceDistanceEvaluator::operator=(SurfaceDistanceEvaluator&&) noexcept =
    default;
SurfaceDistanceEvaluator::~SurfaceDistanceEvaluator() = default;

const ClosestPointIndex& SurfaceDistanceEvaluator::index() const { return impl_->index2; }

double SurfaceDistanceEvaluator::build_seconds() const { return impl_->build_seconds; }

StatusOr<SurfaceDistanceEvaluator> SurfaceDistanceEvaluator::create(const TriangleMesh& s2) {
  SCANRIG_RETURN_IF_ERROR(annotate(validate_mesh(s2), "evaluate: second mesh"));
  const Stopwatch build_watch;
  SCANRIG_ASSIGN_OR_RETURN(ClosestPointIndex index2, ClosestPointIndex::build(s2));
  SCANRIG_ASSIGN_OR_RETURN(std::optional<std::vector<int32_t>> labels2, face_regions(s2));
  auto impl = std::unique_ptr<Impl>(new Impl{&s2, std::move(index2), area_prefix_sums(s2),
                                             std::move(labels2), boundary_features(s2), 0});
  impl->build_seconds = build_watch.seconds();
  return SurfaceDistanceEvaluator(std::move(impl));
}

StatusOr<MetricReport> SurfaceDistanceEvaluator::evaluate(const TriangleMesh& s1,
                                                          const MetricSettings& settings,
                                                          const StageControl& control) const {
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  SCANRIG_RETURN_IF_ERROR(annotate(validate_mesh(s1), "evaluate: first mesh"));
  const TriangleMesh& s2 = *impl_->s2;
  const ClosestPointIndex& index2 = impl_->index2;
  MetricReport report;
  report.threads = resolve_threads(settings.threads);
  int64_t fixed = settings.samples;
  if (fixed == 0 && settings.precise) {
    const double larger = std::max(s1.face_count(), s2.face_count());
    fixed = std::clamp(static_cast<int64_t>(std::ceil(settings.samples_per_face * larger)),
                       settings.min_samples, settings.max_samples);
  }

  control.report("evaluate", 0.0, "building acceleration structures");
  const Stopwatch build_watch;
  const std::vector<double> areas1 = area_prefix_sums(s1);
  std::optional<ClosestPointIndex> index1;
  if (settings.both_directions) {
    SCANRIG_ASSIGN_OR_RETURN(index1, ClosestPointIndex::build(s1));
  }
  report.build_seconds = build_watch.seconds();

  const Stopwatch query_watch;
  SCANRIG_ASSIGN_OR_RETURN(
      report.forward, one_direction(s1, areas1, index2, fixed, settings, settings.seed,
                                    report.threads, control, &report.query_cpu_seconds, nullptr,
                                    impl_->boundary2.empty() ? nullptr : &impl_->boundary2,
                                    &report.forward_observed));
  control.report("evaluate", 0.4, "S1 -> S2 done");
  int64_t queries = report.forward.samples;
  if (settings.both_directions) {
    const std::optional<std::vector<int32_t>>& labels = impl_->labels2;
    RegionSplit split{labels ? &*labels : nullptr, {}, {}};
    SCANRIG_ASSIGN_OR_RETURN(report.backward,
                             one_direction(s2, impl_->areas2, *index1, fixed, settings,
                                           settings.seed + 1, report.threads, control,
                                           &report.query_cpu_seconds, labels ? &split : nullptr));
    queries += report.backward.samples;
    for (int32_t r = 0; labels && r < kSurfaceRegionCount; ++r) {
      if (!(split.area_m2[r] > 0)) continue;
      report.backward_by_region.push_back(
          {r, split.area_m2[r] / report.backward.area_m2, split.distances[r]});
    }
  }
  report.samples_per_direction = std::max(report.forward.samples, report.backward.samples);
  report.hausdorff_m = std::max(report.forward.max_m, report.backward.max_m);
  report.query_seconds = query_watch.seconds();
  report.samples_per_second =
      report.query_seconds > 0 ? static_cast<double>(queries) / report.query_seconds : 0;

  if (settings.per_vertex_error) {
    control.report("evaluate", 0.8, "per-vertex error");
    report.vertex_error_m.assign(s1.positions.size(), 0.0);
    constexpr int64_t kChunk = 4096;
    const int64_t chunks = (s1.vertex_count() + kChunk - 1) / kChunk;
    parallel_chunks(chunks, report.threads, [&](int64_t c) {
      int32_t hint = -1;
      const int64_t end = std::min<int64_t>(s1.vertex_count(), (c + 1) * kChunk);
      for (int64_t v = c * kChunk; v < end; ++v) {
        const SurfaceHit hit =
            index2.closest(s1.positions[v], std::numeric_limits<double>::infinity(), hint);
        hint = hit.face;
        report.vertex_error_m[v] = hit.distance_m;
      }
    });
  }
  control.report("evaluate", 1.0);
  spdlog::debug("evaluate: {} + {} samples in {} + {} rounds, {:.0f} samples/s on {} threads",
                report.forward.samples, report.backward.samples, report.forward.rounds,
                report.backward.rounds, report.samples_per_second, report.threads);
  return report;
}

StatusOr<MetricReport> evaluate(const TriangleMesh& s1, const TriangleMesh& s2,
                                const MetricSettings& settings, const StageControl& control) {
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  SCANRIG_RETURN_IF_ERROR(annotate(validate_mesh(s1), "evaluate: first mesh"));
  SCANRIG_ASSIGN_OR_RETURN(const SurfaceDistanceEvaluator evaluator,
                           SurfaceDistanceEvaluator::create(s2));
  SCANRIG_ASSIGN_OR_RETURN(MetricReport report, evaluator.evaluate(s1, settings, control));
  report.build_seconds += evaluator.build_seconds();
  return report;
}

Status color_by_error(TriangleMesh& mesh, const std::vector<double>& vertex_error_m,
                      double max_error_m) {
  if (vertex_error_m.size() != mesh.positions.size()) {
    return absl::InvalidArgumentError("heat map: " + std::to_string(vertex_error_m.size()) +
                                      " errors for " + std::to_string(mesh.positions.size()) +
                                      " vertices");
  }
  double top = max_error_m;
  if (!(top > 0)) {
    for (double e : vertex_error_m) top = std::max(top, std::isfinite(e) ? e : 0.0);
  }
  mesh.colors.resize(mesh.positions.size());
  for (size_t v = 0; v < vertex_error_m.size(); ++v) {
    const double e = std::isfinite(vertex_error_m[v]) ? vertex_error_m[v] : top;
    const double t = top > 0 ? std::clamp(e / top, 0.0, 1.0) : 0.0;
    // Blue -> cyan -> green -> yellow -> red, linear in four segments.
    const double s = 4 * t;
    const double r = std::clamp(s - 2, 0.0, 1.0);
    const double g = s < 3 ? std::clamp(s, 0.0, 1.0) : 4 - s;
    const double b = std::clamp(2 - s, 0.0, 1.0);
    mesh.colors[v] = Rgba8{static_cast<uint8_t>(std::lround(255 * r)),
                           static_cast<uint8_t>(std::lround(255 * g)),
                           static_cast<uint8_t>(std::lround(255 * b)), 255};
  }
  mesh.scalars["error_m"] = vertex_error_m;
  return absl::OkStatus();
}

std::string format_metric_report(const MetricReport& r) {
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "S1->S2 mean %.4f mm RMS %.4f mm max %.4f mm | S2->S1 mean %.4f mm RMS %.4f mm "
                "max %.4f mm | Hausdorff %.4f mm (%lld samples/direction)",
                r.forward.mean_m * 1e3, r.forward.rms_m * 1e3, r.forward.max_m * 1e3,
                r.backward.mean_m * 1e3, r.backward.rms_m * 1e3, r.backward.max_m * 1e3,
                r.hausdorff_m * 1e3, static_cast<long long>(r.samples_per_direction));
  return buf;
}

}  // namespace scanrig
