// The fit stage on synthetic subjects of both templates (acceptance): subjects with
// 5 mm surface detail, 1 mm scanner noise and 5 % holes (synth/), the template registered to
// their landmarks (register/), then fitted (fit/). Measured against each subject's clean surface
// (with its detail, without noise and holes): Metro-style, samples on the fitted control mesh.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "fit/fit.h"
#include "fit/fit_test_support.h"
#include "model/template.h"
#include "register/register.h"
#include "support/test_data.h"
#include "synth/synth.h"

namespace scanrig {
namespace {

using namespace fit_testing;

void fit_subjects(const Template& tmpl, std::initializer_list<uint64_t> seeds) {
  const double template_min_angle = measure_mesh_quality(tmpl.mesh, tmpl.mesh).min_angle_deg;
  std::printf("%-10s %5s %8s %11s %11s %10s %6s %6s %8s %6s %9s %11s\n", "template", "seed",
              "points", "reg_mean_mm", "fit_mean_mm", "fit_rms_mm", "flips", "degen", "min_deg",
              "iters", "reg_flips", "reg_min_deg");
  for (const uint64_t seed : seeds) {
    SynthSettings ss;
    ss.seed = seed;
    ss.target_triangles =
        50'000;  // the distances hardly depend on the density; the test stays fast
    ss.detail_amplitude_mm = 5;
    ss.noise_mm = 1;
    ss.hole_fraction = 0.05;
    StatusOr<Subject> subject = make_subject(tmpl, ss);
    ASSERT_TRUE(subject.ok()) << subject.status();
    StatusOr<RegisterResult> reg =
        register_to_landmarks(tmpl, subject->landmarks, {.mesh = &subject->scan});
    ASSERT_TRUE(reg.ok()) << reg.status();
    FitSettings fs;
    fs.reference_min_angle_deg = template_min_angle;  // as run_pipeline passes it
    StatusOr<FitResult> r = fit(reg->mesh, scan_from_mesh(subject->scan), fs);
    ASSERT_TRUE(r.ok()) << r.status();

    const DirectionalDistance before = surface_to_surface(reg->mesh, subject->clean);
    const DirectionalDistance after = surface_to_surface(r->mesh, subject->clean);
    const MeshQuality& q = r->report.output_quality;
    const MeshQuality& q0 = r->report.input_quality;
    std::printf("%-10s %5llu %8d %11.3f %11.3f %10.3f %6d %6d %8.2f %6d %9d %11.2f\n",
                tmpl.name.c_str(), static_cast<unsigned long long>(seed), r->report.scan_points,
                1e3 * before.mean_m, 1e3 * after.mean_m, 1e3 * after.rms_m, q.flipped_triangles,
                q.degenerate_triangles, q.min_angle_deg, r->report.iterations, q0.flipped_triangles,
                q0.min_angle_deg);
    EXPECT_LE(after.mean_m, 0.002)
        << tmpl.name << " seed " << seed
        << ": the fitted control mesh must lie within 2 mm mean of the clean ground truth";
    EXPECT_LT(after.mean_m, 0.5 * before.mean_m)
        << tmpl.name << " seed " << seed << ": the fit must at least halve the registration's";
    EXPECT_EQ(q.flipped_triangles, 0) << tmpl.name << " seed " << seed << ": folded triangles";
    EXPECT_EQ(q.degenerate_triangles, 0) << tmpl.name << " seed " << seed << ": degenerate";
    EXPECT_GE(q.min_angle_deg, 0.5 * template_min_angle)
        << tmpl.name << " seed " << seed
        << ": the minimum angle must stay at least half the template's " << template_min_angle;
    EXPECT_FALSE(r->report.poor_fit) << r->report.poor_fit_reason;
  }
  std::printf("(template smallest angle %.2f deg)\n", template_min_angle);
}

TEST(FitSubject, MannequinWithinTwoMillimetresOfTruth) {
  StatusOr<Template> tmpl = load_template("mannequin");
  ASSERT_TRUE(tmpl.ok()) << tmpl.status();
  fit_subjects(*tmpl, {11, 12});
}

TEST(FitSubject, MakehumanWithinTwoMillimetresOfTruth) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  StatusOr<Template> tmpl = load_template("makehuman", (data / "base_model").string());
  ASSERT_TRUE(tmpl.ok()) << tmpl.status();
  fit_subjects(*tmpl, {11, 12});
}

}  // namespace
}  // namespace scanrig
