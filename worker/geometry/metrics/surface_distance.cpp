#include "metrics/surface_distance.h"

#include <spdlog/spdlog.h>

#include <time.h>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <thread>

#include "core/parallel.h"
#include "mesh/regions.h"
#include "mesh/validate.h"
#include "metrics/closest_point_index.h"

namespace scanrig {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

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

// Systematic allocation of `count` samples over the triangles: triangle f gets
// floor(count * C_{f+1} / A + u) - floor(count * C_f / A + u) for one random offset u, i.e. its
// area share rounded up or down, which stratifies the estimate over the surface.
struct SampleAllocation {
  std::vector<double> cumulative;  // size F + 1, prefix sums of areas
  double total = 0;
  int64_t count = 0;
  double offset = 0;
  int64_t first(int32_t f) const {
    if (total <= 0) return 0;
    return static_cast<int64_t>(
        std::floor(static_cast<double>(count) * cumulative[f] / total + offset));
  }
  int64_t samples_of(int32_t f) const { return first(f + 1) - first(f); }
};

SampleAllocation allocate(const TriangleMesh& mesh, int64_t count, uint64_t seed) {
  SampleAllocation a;
  a.cumulative.resize(mesh.faces.size() + 1, 0.0);
  for (int32_t f = 0; f < mesh.face_count(); ++f) {
    a.cumulative[f + 1] = a.cumulative[f] + face_area(mesh, f);
  }
  a.total = a.cumulative.back();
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

struct Accumulator {
  double sum = 0, sum_sq = 0, max = 0;
  int64_t n = 0, within_1mm = 0, within_5mm = 0;
  double cpu_seconds = 0;
  void add(double d) {
    sum += d;
    sum_sq += d * d;
    max = std::max(max, d);
    ++n;
    within_1mm += d <= 1e-3;
    within_5mm += d <= 5e-3;
  }
  void merge(const Accumulator& a) {
    sum += a.sum;
    sum_sq += a.sum_sq;
    max = std::max(max, a.max);
    n += a.n;
    within_1mm += a.within_1mm;
    within_5mm += a.within_5mm;
  }
  DirectionalDistance distance(double area_m2) const {
    DirectionalDistance out;
    out.samples = n;
    out.area_m2 = area_m2;
    if (n > 0) {
      const double count = static_cast<double>(n);
      out.mean_m = sum / count;
      out.rms_m = std::sqrt(sum_sq / count);
      out.max_m = max;
      out.within_1mm_fraction = static_cast<double>(within_1mm) / count;
      out.within_5mm_fraction = static_cast<double>(within_5mm) / count;
    }
    return out;
  }
};

// Per-face labels of S_from and the distances accumulated per label.
struct RegionSplit {
  const std::vector<int32_t>* face_region = nullptr;
  std::vector<DirectionalDistance> distances;  // by label
  std::vector<double> area_m2;                 // by label
};

StatusOr<DirectionalDistance> one_direction(const TriangleMesh& from, const ClosestPointIndex& to,
                                            int64_t count, uint64_t seed, int threads,
                                            const StageControl& control, double* cpu_seconds,
                                            RegionSplit* regions = nullptr) {
  const SampleAllocation alloc = allocate(from, count, seed);
  if (!(alloc.total > 0)) {
    return absl::InvalidArgumentError("evaluate: a mesh has zero surface area");
  }
  constexpr int32_t kChunk = 2048;
  constexpr size_t kMaxCandidates = 64;
  const int64_t chunks = (from.face_count() + kChunk - 1) / kChunk;
  std::vector<Accumulator> partial(chunks);
  const size_t region_count = regions ? kSurfaceRegionCount : 0;
  std::vector<Accumulator> partial_regions(chunks * region_count);
  std::atomic<bool> stopped{false};
  parallel_chunks(chunks, threads, [&](int64_t c) {
    if (stopped || control.cancelled()) {
      stopped = true;
      return;
    }
    Accumulator acc;
    const double cpu0 = thread_cpu_seconds();
    int32_t hint = -1;
    std::vector<std::pair<double, int32_t>> candidates;
    Accumulator* region_acc = nullptr;
    auto add = [&](double d) {
      acc.add(d);
      if (region_acc) region_acc->add(d);
    };
    const int32_t end =
        static_cast<int32_t>(std::min<int64_t>(from.face_count(), (c + 1) * kChunk));
    for (int32_t f = static_cast<int32_t>(c * kChunk); f < end; ++f) {
      if (alloc.samples_of(f) <= 0) continue;
      if (regions) region_acc = &partial_regions[c * region_count + (*regions->face_region)[f]];
      // All samples of one triangle share a candidate list: with centroid c and circumradius
      // r (about c), a sample s has |s - c| <= r, so its closest face lies within
      // D(c) + 2r of c, and dist(s, t) >= dist(c, t) - |s - c| prunes the sorted list.
      const Face& t = from.faces[f];
      const Vec3 x0 = from.positions[t[0]], x1 = from.positions[t[1]], x2 = from.positions[t[2]];
      const Vec3 centre = (x0 + x1 + x2) / 3.0;
      const double r = std::sqrt(std::max(
          {squared_norm(x0 - centre), squared_norm(x1 - centre), squared_norm(x2 - centre)}));
      const SurfaceHit at_centre =
          to.closest(centre, std::numeric_limits<double>::infinity(), hint);
      hint = at_centre.face;
      const bool listed =
          to.faces_within(centre, at_centre.distance_m + 2 * r, kMaxCandidates, &candidates);
      for_samples_of_face(from, alloc, f, seed, [&](Vec3 p) {
        if (!listed) {
          const SurfaceHit hit = to.closest(p, std::numeric_limits<double>::infinity(), hint);
          hint = hit.face;
          add(hit.distance_m);
          return;
        }
        add(to.distance_among(p, centre, candidates));
      });
    }
    acc.cpu_seconds = thread_cpu_seconds() - cpu0;
    partial[c] = acc;
  });
  if (stopped) return absl::CancelledError("evaluate: cancelled");
  Accumulator total;
  for (const Accumulator& a : partial) {  // in chunk order: deterministic
    total.merge(a);
    *cpu_seconds += a.cpu_seconds;
  }
  if (regions) {
    std::vector<Accumulator> by_region(region_count);
    for (int64_t c = 0; c < chunks; ++c) {
      for (size_t r = 0; r < region_count; ++r) {
        by_region[r].merge(partial_regions[c * region_count + r]);
      }
    }
    regions->area_m2.assign(region_count, 0.0);
    for (int32_t f = 0; f < from.face_count(); ++f) {
      regions->area_m2[(*regions->face_region)[f]] += face_area(from, f);
    }
    regions->distances.clear();
    for (size_t r = 0; r < region_count; ++r) {
      regions->distances.push_back(by_region[r].distance(regions->area_m2[r]));
    }
  }
  return total.distance(alloc.total);
}

}  // namespace

Status MetricSettings::validate() const {
  if (samples < 0) return absl::InvalidArgumentError("metric settings: samples must be >= 0");
  if (!(samples_per_face > 0) || !std::isfinite(samples_per_face)) {
    return absl::InvalidArgumentError("metric settings: samples_per_face must be > 0");
  }
  if (min_samples < 1 || max_samples < min_samples) {
    return absl::InvalidArgumentError("metric settings: need 1 <= min_samples <= max_samples");
  }
  if (threads < 0) return absl::InvalidArgumentError("metric settings: threads must be >= 0");
  return absl::OkStatus();
}

std::vector<Vec3> sample_surface_uniform(const TriangleMesh& mesh, int64_t count, uint64_t seed,
                                         std::vector<int32_t>* faces) {
  std::vector<Vec3> out;
  if (count <= 0 || mesh.faces.empty()) return out;
  const SampleAllocation alloc = allocate(mesh, count, seed);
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

StatusOr<MetricReport> evaluate(const TriangleMesh& s1, const TriangleMesh& s2,
                                const MetricSettings& settings, const StageControl& control) {
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  SCANRIG_RETURN_IF_ERROR(annotate(validate_mesh(s1), "evaluate: first mesh"));
  SCANRIG_RETURN_IF_ERROR(annotate(validate_mesh(s2), "evaluate: second mesh"));
  MetricReport report;
  report.threads = resolve_threads(settings.threads);
  int64_t n = settings.samples;
  if (n == 0) {
    const double larger = std::max(s1.face_count(), s2.face_count());
    n = std::clamp(static_cast<int64_t>(std::ceil(settings.samples_per_face * larger)),
                   settings.min_samples, settings.max_samples);
  }
  report.samples_per_direction = n;

  control.report("evaluate", 0.0, "building acceleration structures");
  const auto t_build = Clock::now();
  SCANRIG_ASSIGN_OR_RETURN(ClosestPointIndex index2, ClosestPointIndex::build(s2));
  std::optional<ClosestPointIndex> index1;
  if (settings.both_directions) {
    SCANRIG_ASSIGN_OR_RETURN(index1, ClosestPointIndex::build(s1));
  }
  report.build_seconds = seconds_since(t_build);

  const auto t_query = Clock::now();
  SCANRIG_ASSIGN_OR_RETURN(report.forward,
                           one_direction(s1, index2, n, settings.seed, report.threads, control,
                                         &report.query_cpu_seconds));
  control.report("evaluate", 0.4, "S1 -> S2 done");
  int64_t queries = report.forward.samples;
  if (settings.both_directions) {
    SCANRIG_ASSIGN_OR_RETURN(const std::optional<std::vector<int32_t>> labels, face_regions(s2));
    RegionSplit split{labels ? &*labels : nullptr, {}, {}};
    SCANRIG_ASSIGN_OR_RETURN(
        report.backward, one_direction(s2, *index1, n, settings.seed + 1, report.threads, control,
                                       &report.query_cpu_seconds, labels ? &split : nullptr));
    queries += report.backward.samples;
    for (int32_t r = 0; labels && r < kSurfaceRegionCount; ++r) {
      if (!(split.area_m2[r] > 0)) continue;
      report.backward_by_region.push_back(
          {r, split.area_m2[r] / report.backward.area_m2, split.distances[r]});
    }
  }
  report.hausdorff_m = std::max(report.forward.max_m, report.backward.max_m);
  report.query_seconds = seconds_since(t_query);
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
  spdlog::debug("evaluate: {} samples/direction, {:.0f} samples/s on {} threads", n,
                report.samples_per_second, report.threads);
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
