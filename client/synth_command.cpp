// scanrig synth --template mannequin --seed 7 --triangles 250000 --out DIR [--noise-mm 1]
// [--holes 0.05] [--outliers 0.01] [--detail-mm 5] [--landmark-noise-mm 5]
// [--garment skirt|robe|cape|sleeves] [--prop staff|shield|bag]: a synthetic subject
// with ground truth (worker/geometry/synth/synth.h): DIR/scan.drc, scan.ply, landmarks.json
// (+ landmarks_noisy.json), truth.json, truth_clean.ply.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <string>

#include "client/command.h"
#include "model/template.h"
#include "synth/synth.h"

namespace scanrig::cli {
namespace {

struct SynthOptions {
  std::string template_name = "mannequin";
  std::string out;
  std::string garment = "none";
  std::string prop = "none";
  SynthSettings settings;
};

int run_synth(SynthOptions o) {
  const auto fail = [](const Status& s) {
    std::fprintf(stderr, "scanrig synth: %s\n", std::string(s.message()).c_str());
    return kExitFailed;
  };
  StatusOr<GarmentKind> garment = parse_garment(o.garment);
  if (!garment.ok()) return fail(garment.status());
  StatusOr<PropKind> prop = parse_prop(o.prop);
  if (!prop.ok()) return fail(prop.status());
  o.settings.garment = *garment;
  o.settings.prop = *prop;
  if (const Status s = o.settings.validate(); !s.ok()) return fail(s);
  StatusOr<Template> tmpl = load_template(o.template_name);
  if (!tmpl.ok()) return fail(tmpl.status());
  StatusOr<Subject> subject = make_subject(*tmpl, o.settings);
  if (!subject.ok()) return fail(subject.status());
  if (const Status s = write_subject(*subject, tmpl->skeleton, o.out); !s.ok()) return fail(s);
  const SynthReport& r = subject->report;
  std::printf(
      "subject from %s, seed %llu: clean %lld triangles, scan %lld triangles "
      "(%.1f %% of the area in holes, %lld outlier triangles), %zu landmarks, %.2f s\n",
      o.template_name.c_str(), static_cast<unsigned long long>(o.settings.seed),
      static_cast<long long>(r.clean_triangles), static_cast<long long>(r.scan_triangles),
      100 * r.hole_area_fraction, static_cast<long long>(r.outlier_triangles),
      subject->landmarks.points.size(), r.seconds);
  if (o.settings.garment != GarmentKind::kNone || o.settings.prop != PropKind::kNone) {
    std::printf(
        "dressed: %s, prop %s; clean area body %.3f m2, garment %.3f m2, prop %.3f m2 "
        "(%lld body triangles hidden); scan.ply's vertex property \"region\" says "
        "which is which\n",
        std::string(garment_name(o.settings.garment)).c_str(),
        std::string(prop_name(o.settings.prop)).c_str(), r.region_area_m2[0], r.region_area_m2[1],
        r.region_area_m2[2], static_cast<long long>(r.hidden_body_triangles));
  }
  std::printf("wrote %s/{scan.drc, scan.ply, landmarks.json%s, truth.json, truth_clean.ply}\n",
              o.out.c_str(),
              subject->noisy_landmarks.points.empty() ? "" : ", landmarks_noisy.json");
  return kExitOk;
}

}  // namespace

void add_synth_command(CLI::App& app, CommandResult& result) {
  auto o = std::make_shared<SynthOptions>();
  CLI::App* cmd = app.add_subcommand(
      "synth", "Make a synthetic subject with ground truth (pose, lengths, clean surface)");
  SynthSettings& s = o->settings;
  cmd->add_option("--template", o->template_name,
                  "mannequin, makehuman (from $SCANRIG_MAKEHUMAN_DIR) or a NAME.glb path")
      ->capture_default_str();
  cmd->add_option("--seed", s.seed, "random seed (same seed, same bytes)")->capture_default_str();
  cmd->add_option("--triangles", s.target_triangles, "triangles of the surface, 10^4 .. 10^6")
      ->capture_default_str();
  cmd->add_option("--out", o->out, "output directory")->required();
  cmd->add_option("--noise-mm", s.noise_mm, "scanner noise along the normal, sigma (mm)")
      ->capture_default_str();
  cmd->add_option("--holes", s.hole_fraction, "fraction of the area removed as holes")
      ->capture_default_str();
  cmd->add_option("--outliers", s.outlier_fraction,
                  "floating outlier triangles, as a fraction of the scan's vertices")
      ->capture_default_str();
  cmd->add_option("--detail-mm", s.detail_amplitude_mm, "amplitude of the surface folds (mm)")
      ->capture_default_str();
  cmd->add_option("--shape-mm", s.shape_amplitude_mm, "amplitude of the body-shape variation (mm)")
      ->capture_default_str();
  cmd->add_option("--landmark-noise-mm", s.landmark_noise_mm,
                  "also write landmarks_noisy.json with this sigma (mm); 0 = do not")
      ->capture_default_str();
  cmd->add_option("--pose-fraction", s.pose_fraction,
                  "draw each DOF within this fraction of its bounds")
      ->capture_default_str();
  cmd->add_option("--garment", o->garment,
                  "loose garment over the body: none, skirt, robe, cape or sleeves")
      ->capture_default_str();
  cmd->add_option("--prop", o->prop, "hand-held prop: none, staff, shield or bag")
      ->capture_default_str();
  cmd->add_option("--length-variation", s.length_variation,
                  "segment lengths within rest * (1 +- this)")
      ->capture_default_str();
  cmd->callback([o, &result] { result.exit_code = run_synth(*o); });
}

}  // namespace scanrig::cli
