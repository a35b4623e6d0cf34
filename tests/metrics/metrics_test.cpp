// Metro-style distances (paper section 6.1, Eq. 22-23) against independent brute-force
// references: exact point-to-triangle distances over every triangle, and independent i.i.d.
// area-uniform sampling.
#include <gtest/gtest.h>

#include <tuple>

#include <algorithm>
#include <cmath>
#include <random>

#include "map/procedural.h"
#include "mesh/regions.h"
#include "metrics/closest_point_index.h"
#include "metrics/surface_distance.h"

namespace scanrig {
namespace {

using testing::make_detailed_sphere_scan;
using testing::make_uv_sphere;

// Brute force, written differently from the library (plane projection + segment distances),
// so that a shared mistake is unlikely.
double segment_distance(Vec3 p, Vec3 a, Vec3 b) {
  const Vec3 ab = b - a;
  const double len2 = dot(ab, ab);
  const double t = len2 > 0 ? std::clamp(dot(p - a, ab) / len2, 0.0, 1.0) : 0.0;
  return norm(p - (a + t * ab));
}
double brute_triangle_distance(Vec3 p, Vec3 a, Vec3 b, Vec3 c) {
  const Vec3 n = cross(b - a, c - a);
  const double n2 = dot(n, n);
  if (n2 > 0) {
    const Vec3 q = p - (dot(p - a, n) / n2) * n;  // projection onto the plane
    const double s0 = dot(cross(b - a, q - a), n), s1 = dot(cross(c - b, q - b), n),
                 s2 = dot(cross(a - c, q - c), n);
    if (s0 >= 0 && s1 >= 0 && s2 >= 0) return norm(p - q);
  }
  return std::min(
      {segment_distance(p, a, b), segment_distance(p, b, c), segment_distance(p, c, a)});
}
double brute_distance(Vec3 p, const TriangleMesh& m) {
  double best = 1e300;
  for (const Face& f : m.faces) {
    best = std::min(
        best, brute_triangle_distance(p, m.positions[f[0]], m.positions[f[1]], m.positions[f[2]]));
  }
  return best;
}

// i.i.d. area-uniform samples through the area CDF (not the library's systematic sampler).
struct BruteStats {
  double mean = 0, rms = 0, max = 0;
};
BruteStats brute_reference(const TriangleMesh& from, const TriangleMesh& to, int samples,
                           unsigned seed) {
  std::vector<double> cdf;
  double total = 0;
  for (const Face& f : from.faces) {
    total += 0.5 * norm(cross(from.positions[f[1]] - from.positions[f[0]],
                              from.positions[f[2]] - from.positions[f[0]]));
    cdf.push_back(total);
  }
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0, 1);
  BruteStats s;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < samples; ++i) {
    const size_t f = std::lower_bound(cdf.begin(), cdf.end(), U(rng) * total) - cdf.begin();
    const Face& t = from.faces[std::min(f, from.faces.size() - 1)];
    double u = U(rng), v = U(rng);
    if (u + v > 1) u = 1 - u, v = 1 - v;
    const Vec3 p = from.positions[t[0]] + u * (from.positions[t[1]] - from.positions[t[0]]) +
                   v * (from.positions[t[2]] - from.positions[t[0]]);
    const double d = brute_distance(p, to);
    sum += d;
    sum2 += d * d;
    s.max = std::max(s.max, d);
  }
  s.mean = sum / samples;
  s.rms = std::sqrt(sum2 / samples);
  return s;
}

TriangleMesh transformed(TriangleMesh m, Vec3 scale, Vec3 shift) {
  for (Vec3& p : m.positions) p = Vec3{p.x * scale.x, p.y * scale.y, p.z * scale.z} + shift;
  return m;
}

TEST(MetricSettings, DefaultsAreValid) {
  EXPECT_TRUE(MetricSettings{}.validate().ok()) << "default metric settings must validate";
  MetricSettings bad;
  bad.samples = -1;
  EXPECT_FALSE(bad.validate().ok()) << "negative sample count must be rejected";
}

TEST(ClosestPointIndex, MatchesBruteForceExactly) {
  const TriangleMesh target = make_detailed_sphere_scan(0.4, 40, 20);
  auto index = ClosestPointIndex::build(target);
  ASSERT_TRUE(index.ok()) << index.status();
  std::mt19937_64 rng(7);
  std::normal_distribution<double> N(0, 1);
  std::uniform_real_distribution<double> R(0.3, 0.6);
  double worst = 0;
  int32_t hint = -1;
  for (int i = 0; i < 3000; ++i) {
    const Vec3 p = R(rng) * normalized(Vec3{N(rng), N(rng), N(rng)});
    // Alternate cold and (deliberately poor) warm starts: neither may change the answer.
    const SurfaceHit hit =
        index->closest(p, std::numeric_limits<double>::infinity(), i % 2 ? hint : -1);
    hint = (hit.face + 97) % target.face_count();
    ASSERT_TRUE(hit.found()) << "no closest point found for query " << i;
    const double ref = brute_distance(p, target);
    worst = std::max(worst, std::abs(hit.distance_m - ref));
    EXPECT_NEAR(norm(hit.point - p), hit.distance_m, 1e-12) << "hit point inconsistent";
  }
  EXPECT_LT(worst, 1e-9) << "index distance differs from brute force by " << worst << " m";
}

TEST(ClosestPointIndex, RespectsMaxDistance) {
  const TriangleMesh target = make_uv_sphere(0.4, 16, 8);
  auto index = ClosestPointIndex::build(target);
  ASSERT_TRUE(index.ok());
  EXPECT_FALSE(index->closest({0, 0, 2.0}, 0.5).found()) << "a point 1.6 m away is beyond 0.5 m";
  EXPECT_TRUE(index->closest({0, 0, 2.0}, 1.7).found()) << "but within 1.7 m";
}

TEST(Evaluate, AgreesWithBruteForceOnThreePairs) {
  const TriangleMesh sphere = make_uv_sphere(0.4, 32, 16);
  struct Pair {
    const char* name;
    TriangleMesh from, to;
  };
  const Pair pairs[] = {
      {"detailed scan -> control sphere", make_detailed_sphere_scan(0.4, 64, 32), sphere},
      {"offset larger sphere -> sphere", transformed(sphere, {1.025, 1.025, 1.025}, {0.01, 0, 0}),
       sphere},
      {"ellipsoid -> sphere", transformed(sphere, {1.1, 0.92, 1.0}, {0, 0, 0.005}), sphere},
  };
  for (const Pair& pair : pairs) {
    MetricSettings settings;
    settings.per_vertex_error = false;
    auto ours = evaluate(pair.from, pair.to, settings);
    ASSERT_TRUE(ours.ok()) << pair.name << ": " << ours.status();
    const BruteStats ref = brute_reference(pair.from, pair.to, 40000, 11);
    EXPECT_NEAR(ours->forward.mean_m / ref.mean, 1.0, 0.01)
        << pair.name << ": mean " << ours->forward.mean_m << " vs brute force " << ref.mean;
    EXPECT_NEAR(ours->forward.rms_m / ref.rms, 1.0, 0.01)
        << pair.name << ": RMS " << ours->forward.rms_m << " vs brute force " << ref.rms;
    EXPECT_LE(ref.max, ours->forward.max_m * 1.05)
        << pair.name << ": brute-force max far above ours (missed the worst region?)";
    EXPECT_GT(ours->backward.samples, 0) << pair.name << ": reverse direction not measured";
    EXPECT_DOUBLE_EQ(ours->hausdorff_m, std::max(ours->forward.max_m, ours->backward.max_m))
        << pair.name << ": Hausdorff is the larger one-sided maximum";
  }
}

TEST(Evaluate, SequentialSamplingMeetsItsBoundAgainstADenseReference) {
  // The default (rounds of samples until mean and RMS are within 0.9 % at 3 standard errors)
  // against a 3M-sample estimate, over two seeds; the benchmark prints the full table.
  const TriangleMesh scan = make_detailed_sphere_scan(0.4, 128, 64);
  const TriangleMesh control = make_uv_sphere(0.4, 32, 16);
  MetricSettings dense;
  dense.samples = 3'000'000;
  dense.per_vertex_error = false;
  dense.seed = 1000;
  auto ref = evaluate(control, scan, dense);
  ASSERT_TRUE(ref.ok()) << ref.status();
  EXPECT_EQ(ref->forward.rounds, 1) << "a fixed count is one round";
  for (uint64_t seed = 1; seed <= 2; ++seed) {
    MetricSettings settings;
    settings.per_vertex_error = false;
    settings.seed = seed;
    auto r = evaluate(control, scan, settings);
    ASSERT_TRUE(r.ok()) << r.status();
    for (const auto& [name, d, d_ref] : {std::tuple{"forward", r->forward, ref->forward},
                                         std::tuple{"backward", r->backward, ref->backward}}) {
      EXPECT_LT(d.samples, dense.samples) << name << ": no fewer samples than the reference";
      EXPECT_LE(d.mean_bound_m, settings.target_relative_error * d.mean_m * 1.0001)
          << name << ": stopped before the mean's bound met the target, seed " << seed;
      EXPECT_LE(d.rms_bound_m, settings.target_relative_error * d.rms_m * 1.0001)
          << name << ": stopped before the RMS's bound met the target, seed " << seed;
      EXPECT_NEAR(d.mean_m / d_ref.mean_m, 1.0, 0.01) << name << ": mean, seed " << seed;
      EXPECT_NEAR(d.rms_m / d_ref.rms_m, 1.0, 0.01) << name << ": RMS, seed " << seed;
      EXPECT_LE(std::abs(d.mean_m - d_ref.mean_m), d.mean_bound_m + d_ref.mean_bound_m)
          << name << ": the two estimates' bounds do not overlap, seed " << seed;
    }
  }
}

TEST(Evaluate, PreciseKeepsTheFixedDensity) {
  const TriangleMesh scan = make_detailed_sphere_scan(0.4, 48, 24);
  const TriangleMesh control = make_uv_sphere(0.4, 16, 8);
  MetricSettings settings;
  settings.precise = true;
  settings.per_vertex_error = false;
  auto r = evaluate(control, scan, settings);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->samples_per_direction, settings.min_samples)
      << "small meshes use the floor of the fixed density";
  EXPECT_EQ(r->forward.rounds, 1) << "a fixed count is one round";
  EXPECT_GT(r->forward.mean_bound_m, 0) << "the bound is reported for a fixed count too";
}

TEST(Evaluate, OneEvaluatorServesManyMeshes) {
  // The pipeline's use: one structure over the scan, every level measured against it.
  const TriangleMesh scan = make_detailed_sphere_scan(0.4, 64, 32);
  auto to_scan = SurfaceDistanceEvaluator::create(scan);
  ASSERT_TRUE(to_scan.ok()) << to_scan.status();
  MetricSettings settings;
  settings.samples = 100'000;
  for (int n : {8, 16, 32}) {
    const TriangleMesh level = make_uv_sphere(0.4, 2 * n, n);
    auto shared = to_scan->evaluate(level, settings);
    auto one_off = evaluate(level, scan, settings);
    ASSERT_TRUE(shared.ok() && one_off.ok()) << "level " << n;
    EXPECT_DOUBLE_EQ(shared->forward.mean_m, one_off->forward.mean_m) << "level " << n;
    EXPECT_DOUBLE_EQ(shared->backward.rms_m, one_off->backward.rms_m) << "level " << n;
  }
}

TEST(Evaluate, IdenticalSurfacesStopAtTheAbsoluteFloor) {
  const TriangleMesh sphere = make_uv_sphere(0.4, 32, 16);
  MetricSettings settings;
  settings.per_vertex_error = false;
  auto r = evaluate(sphere, sphere, settings);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->forward.rounds, 1) << "a zero distance needs no second round";
  EXPECT_LT(r->forward.mean_m, 1e-9) << "a surface is at distance 0 from itself";
}

TEST(Evaluate, ConcentricSpheresGiveTheRadiusGap) {
  // Inscribed polyhedra of radius 0.4 and 0.5 with the same tessellation: every point of the
  // outer one is 0.1 m x (cosine of its angle to the face normal) from the inner one; the mean
  // lies between the face-centre and vertex gaps.
  const TriangleMesh inner = make_uv_sphere(0.4, 48, 24);
  const TriangleMesh outer = make_uv_sphere(0.5, 48, 24);
  auto r = evaluate(outer, inner, MetricSettings{});
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_NEAR(r->forward.mean_m, 0.1, 0.002) << "mean outer -> inner";
  EXPECT_LE(r->forward.max_m, 0.1 + 1e-9) << "no point is farther than the radius gap";
  EXPECT_EQ(r->vertex_error_m.size(), outer.positions.size()) << "one error per vertex";
  for (double e : r->vertex_error_m) ASSERT_NEAR(e, 0.1, 0.002) << "vertex error off";
}

TEST(Evaluate, CoverageIsTheShareOfAreaWithinOneAndFiveMillimetres) {
  // The same sphere at a 3 mm larger radius: every point of it is 3 mm x cos(angle) from the
  // smaller one, i.e. between 1 and 5 mm, so none within 1 mm and all within 5 mm.
  const TriangleMesh a = make_uv_sphere(0.4, 48, 24);
  const TriangleMesh b = make_uv_sphere(0.403, 48, 24);
  MetricSettings settings;
  settings.samples = 200'000;
  auto same = evaluate(a, a, settings);
  ASSERT_TRUE(same.ok()) << same.status();
  EXPECT_DOUBLE_EQ(same->backward.within_1mm_fraction, 1.0) << "a mesh covers itself";
  EXPECT_DOUBLE_EQ(same->forward.within_5mm_fraction, 1.0) << "a mesh covers itself";
  auto apart = evaluate(a, b, settings);
  ASSERT_TRUE(apart.ok()) << apart.status();
  EXPECT_LT(apart->backward.within_1mm_fraction, 0.001) << "3 mm apart: nothing within 1 mm";
  EXPECT_DOUBLE_EQ(apart->backward.within_5mm_fraction, 1.0) << "3 mm apart: all within 5 mm";
  EXPECT_TRUE(apart->backward_by_region.empty()) << "an unlabelled scan has no region split";
}

TEST(Evaluate, ReconstructionOverAScanHoleIsMeasuredApart) {
  // The scan is the sphere without its cap z > 0.3 m; the reconstruction is the whole sphere,
  // so its cap lies over the scan's hole: the closest scan point of every cap point is on the
  // hole's rim (distance grows with the angle on a sphere), and every other point lies on the
  // scan itself.
  const TriangleMesh reconstruction = make_uv_sphere(0.4, 48, 24);
  TriangleMesh scan;
  scan.positions = reconstruction.positions;
  double cap_area = 0, total_area = 0;
  for (const Face& f : reconstruction.faces) {
    const Vec3 a = reconstruction.positions[f[0]], b = reconstruction.positions[f[1]],
               c = reconstruction.positions[f[2]];
    const double area = 0.5 * norm(cross(b - a, c - a));
    total_area += area;
    if ((a.z + b.z + c.z) / 3 > 0.3) {
      cap_area += area;
    } else {
      scan.faces.push_back(f);
    }
  }
  ASSERT_GT(cap_area, 0.02 * total_area) << "the test needs a real hole";
  MetricSettings settings;
  settings.samples = 400'000;
  auto open = evaluate(reconstruction, scan, settings);
  ASSERT_TRUE(open.ok()) << open.status();
  EXPECT_NEAR(open->forward.over_holes_fraction, cap_area / total_area, 0.002)
      << "the cap's share of the reconstruction is over the hole";
  EXPECT_GT(open->forward.mean_m, 1e-3) << "the cap is far from the rim on average";
  EXPECT_LT(open->forward_observed.mean_m, 1e-9) << "where the scan has surface it matches";
  EXPECT_NEAR(open->forward_observed.area_m2, total_area - cap_area, 0.002 * total_area);
  EXPECT_EQ(open->backward.over_holes_fraction, 0) << "the reconstruction is closed";

  auto closed = evaluate(reconstruction, make_uv_sphere(0.41, 48, 24), settings);
  ASSERT_TRUE(closed.ok()) << closed.status();
  EXPECT_EQ(closed->forward.over_holes_fraction, 0) << "a closed scan has no holes";
  EXPECT_EQ(closed->forward_observed.mean_m, closed->forward.mean_m);
  EXPECT_EQ(closed->forward_observed.rms_m, closed->forward.rms_m);
}

TEST(Evaluate, SplitsTheScanErrorByRegionLabel) {
  // The "scan" is the sphere with its z > 0 half labelled garment and pushed out by 3 mm: the
  // body half is explained exactly, the garment half 3 mm off.
  const TriangleMesh reconstruction = make_uv_sphere(0.4, 48, 24);
  TriangleMesh scan = reconstruction;
  std::vector<double>& label = scan.scalars[std::string(kRegionScalar)];
  label.assign(scan.positions.size(), 0.0);
  for (size_t v = 0; v < scan.positions.size(); ++v) {
    if (scan.positions[v].z > 1e-9) {
      label[v] = static_cast<double>(SurfaceRegion::kGarment);
      scan.positions[v] *= 0.403 / 0.4;
    }
  }
  MetricSettings settings;
  settings.samples = 400'000;
  auto r = evaluate(reconstruction, scan, settings);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->backward_by_region.size(), 2u) << "body and garment present, no prop";
  const RegionDistance& body = r->backward_by_region[0];
  const RegionDistance& garment = r->backward_by_region[1];
  EXPECT_EQ(body.region, static_cast<int32_t>(SurfaceRegion::kBody));
  EXPECT_EQ(garment.region, static_cast<int32_t>(SurfaceRegion::kGarment));
  EXPECT_NEAR(body.area_fraction + garment.area_fraction, 1.0, 1e-9) << "the regions tile the scan";
  EXPECT_NEAR(garment.area_fraction, 0.5, 0.05) << "half the sphere is garment";
  EXPECT_LT(body.backward.mean_m, 1e-6) << "the body half is explained exactly";
  EXPECT_NEAR(garment.backward.mean_m, 3e-3, 0.4e-3) << "the garment half is 3 mm off";
  EXPECT_NEAR(
      r->backward.mean_m,
      body.area_fraction * body.backward.mean_m + garment.area_fraction * garment.backward.mean_m,
      0.05e-3)
      << "the regions' means average to the whole";
  label[0] = 7;
  EXPECT_EQ(evaluate(reconstruction, scan, settings).status().code(),
            absl::StatusCode::kInvalidArgument)
      << "a label outside body / garment / prop is rejected";
}

TEST(Evaluate, IsDeterministicAndThreadCountIndependent) {
  const TriangleMesh a = make_detailed_sphere_scan(0.4, 48, 24);
  const TriangleMesh b = make_uv_sphere(0.4, 24, 12);
  MetricSettings one, two;
  one.threads = 1;
  two.threads = 2;
  one.samples = two.samples = 200'000;
  auto r1 = evaluate(a, b, one), r2 = evaluate(a, b, two);
  ASSERT_TRUE(r1.ok() && r2.ok());
  EXPECT_DOUBLE_EQ(r1->forward.mean_m, r2->forward.mean_m) << "thread count changed the result";
  EXPECT_DOUBLE_EQ(r1->backward.rms_m, r2->backward.rms_m) << "thread count changed the result";
}

TEST(Evaluate, RejectsBadInput) {
  const TriangleMesh sphere = make_uv_sphere(0.4, 8, 4);
  EXPECT_EQ(evaluate(TriangleMesh{}, sphere).status().code(), absl::StatusCode::kInvalidArgument)
      << "empty first mesh";
  TriangleMesh broken = sphere;
  broken.faces[0][1] = 100000;
  EXPECT_EQ(evaluate(sphere, broken).status().code(), absl::StatusCode::kInvalidArgument)
      << "face index out of range";
  MetricSettings bad;
  bad.threads = -2;
  EXPECT_FALSE(evaluate(sphere, sphere, bad).ok()) << "bad settings";
}

TEST(HeatMap, ColoursFollowTheError) {
  TriangleMesh m = make_uv_sphere(0.4, 8, 4);
  std::vector<double> err(m.positions.size(), 0.0);
  err[1] = 1e-3;
  err[2] = 0.5e-3;
  ASSERT_TRUE(color_by_error(m, err).ok());
  ASSERT_EQ(m.colors.size(), m.positions.size()) << "one colour per vertex";
  EXPECT_GT(m.colors[1].r, 200) << "the largest error is red";
  EXPECT_LT(m.colors[1].b, 50) << "the largest error is not blue";
  EXPECT_GT(m.colors[0].b, 100) << "zero error is blue";
  EXPECT_EQ(m.scalars.at("error_m")[1], 1e-3) << "values stored for the PLY";
  EXPECT_FALSE(color_by_error(m, {1.0}).ok()) << "wrong count is rejected";
}

}  // namespace
}  // namespace scanrig
