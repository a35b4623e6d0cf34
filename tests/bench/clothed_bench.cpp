// Clothed, draped and prop-holding subjects through the whole pipeline, both directions measured:
// synthetic subjects dressed by synth/garment.h (skirt, robe, cape, sleeves; staff, shield, bag)
// on both templates, and the landmarked statues of ../shared/data/scans_fullbody (Zenobia: robe
// and cloak; Dancing Girl: dress). Each is run exactly as `scanrig run` runs it (report.json is
// read back), and the table gives per case the level-3 error in both directions, the coverage
// (share of the scan's area within 1 / 5 mm), the share outside every normal volume, the scan's
// error by region where the scan is labelled, and the verdict. Statues get every level.
//
//   clothed_bench [SEEDS=2] [TRIANGLES=100000] [synthetic|statues|all=all]
//
// The makehuman rows need ../shared/data/base_model, the statues ../shared/data/scans_fullbody
// (or $SCANRIG_SHARED_DATA); they are left out with a message otherwise.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "model/template.h"
#include "pipeline/run.h"
#include "support/test_data.h"
#include "synth/synth.h"

using namespace scanrig;
using json = nlohmann::json;
namespace fs = std::filesystem;

namespace {

double mm(const json& j) { return 1e3 * j.get<double>(); }
double pct(const json& j) { return 1e2 * j.get<double>(); }

std::string region_cell(const json& metrics, const char* region) {
  const json& by = metrics["backward_by_region"];
  if (!by.contains(region)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2f/%.2f", mm(by[region]["mean_m"]), mm(by[region]["rms_m"]));
  return buf;
}

void print_header() {
  std::printf("%-10s %-16s %4s %5s %15s %15s %7s %7s %8s %8s %12s %12s %-7s %s\n", "template",
              "case", "seed", "level", "fwd mean/RMS", "back mean/RMS", "cov1 %", "cov5 %",
              "unmap %", "resid %", "garment b.", "prop b.", "control", "verdict");
}

void print_row(const std::string& tmpl, const std::string& name, int seed, const json& report,
               const json& row) {
  const json& m = row["metrics"];
  char fwd[40], back[40];
  std::snprintf(fwd, sizeof fwd, "%.2f/%.2f", mm(m["forward"]["mean_m"]),
                mm(m["forward"]["rms_m"]));
  std::snprintf(back, sizeof back, "%.2f/%.2f", mm(m["backward"]["mean_m"]),
                mm(m["backward"]["rms_m"]));
  const std::string control =
      report.contains("garment") ? report["garment"].value("variant", "-") : "-";
  std::printf("%-10s %-16s %4d %5s %15s %15s %7.2f %7.2f %8.2f %8.2f %12s %12s %-7s %s\n",
              tmpl.c_str(), name.c_str(), seed, row["level"].get<std::string>().c_str(), fwd, back,
              pct(row["coverage_1mm"]), pct(row["coverage_5mm"]),
              pct(row["unmapped_area_fraction"]), pct(row["residual_area_fraction"]),
              region_cell(m, "garment").c_str(), region_cell(m, "prop").c_str(), control.c_str(),
              report.value("poor_fit", false) ? "poor" : "good");
}

// Runs the pipeline to "evaluate"; the report, or a null json on failure.
json run(const std::string& scan, const std::string& landmarks, const std::string& tmpl,
         const std::string& makehuman_dir, const fs::path& out, const std::string& settings) {
  PipelineRequest request;
  request.scan_path = scan;
  request.landmarks_path = landmarks;
  request.template_name = tmpl;
  request.makehuman_dir = makehuman_dir;
  request.out_dir = out.string();
  request.last_stage = "evaluate";
  request.settings_json = settings;
  const StatusOr<PipelineOutcome> outcome = run_pipeline(request, StageControl{});
  if (!outcome.ok()) {
    std::fprintf(stderr, "%s: %s\n", scan.c_str(), std::string(outcome.status().message()).c_str());
    return json();
  }
  std::ifstream in(out / "report.json");
  return json::parse(in, nullptr, false);
}

struct Case {
  GarmentKind garment;
  PropKind prop;
};

void synthetic(const std::string& tmpl_name, const std::string& makehuman_dir, int seeds,
               int64_t triangles, const fs::path& work) {
  StatusOr<Template> tmpl = load_template(tmpl_name, makehuman_dir);
  if (!tmpl.ok()) {
    std::printf("%s left out: %s\n", tmpl_name.c_str(),
                std::string(tmpl.status().message()).c_str());
    return;
  }
  const Case cases[] = {
      {GarmentKind::kNone, PropKind::kNone},    {GarmentKind::kSkirt, PropKind::kNone},
      {GarmentKind::kRobe, PropKind::kNone},    {GarmentKind::kCape, PropKind::kNone},
      {GarmentKind::kSleeves, PropKind::kNone}, {GarmentKind::kNone, PropKind::kStaff},
      {GarmentKind::kNone, PropKind::kShield},  {GarmentKind::kNone, PropKind::kBag}};
  for (const Case& c : cases) {
    for (int seed = 1; seed <= seeds; ++seed) {
      SynthSettings ss;
      ss.seed = static_cast<uint64_t>(seed);
      ss.target_triangles = triangles;
      ss.garment = c.garment;
      ss.prop = c.prop;
      const std::string name =
          std::string(garment_name(c.garment)) + "+" + std::string(prop_name(c.prop));
      StatusOr<Subject> subject = make_subject(*tmpl, ss);
      if (!subject.ok()) {
        std::fprintf(stderr, "synth %s: %s\n", name.c_str(),
                     std::string(subject.status().message()).c_str());
        continue;
      }
      const fs::path dir = work / (tmpl_name + "_" + name + "_" + std::to_string(seed));
      if (!write_subject(*subject, tmpl->skeleton, dir.string()).ok()) continue;
      // scan.ply: it carries the region labels (the Draco file does not).
      const json report =
          run((dir / "scan.ply").string(), (dir / "landmarks.json").string(), tmpl_name,
              makehuman_dir, dir / "out", R"({"max_level": 3, "adaptive": {"enabled": false}})");
      if (report.is_null() || !report.contains("levels")) continue;
      print_row(tmpl_name, name, seed, report, report["levels"][3]);
      fs::remove_all(dir);
    }
  }
}

void statues(const fs::path& data, const fs::path& work) {
  for (const char* name : {"zenobia_figure", "dancing_girl_figure"}) {
    const fs::path scan = data / "scans_fullbody" / (std::string(name) + ".ply");
    const fs::path landmarks = data / "scans_fullbody" / (std::string(name) + ".landmarks.json");
    if (!fs::exists(scan) || !fs::exists(landmarks)) {
      std::printf("%s left out: %s or its landmarks are absent\n", name, scan.c_str());
      continue;
    }
    const auto t0 = std::chrono::steady_clock::now();
    const json report = run(scan.string(), landmarks.string(), "mannequin", "", work / name, "");
    if (report.is_null() || !report.contains("levels")) continue;
    for (const json& row : report["levels"]) print_row("mannequin", name, 0, report, row);
    std::printf("  %s: %.1f s; verdict: %s\n", name,
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
                report.value("poor_fit", false)
                    ? report["poor_fit_reason"].get<std::string>().c_str()
                    : "good fit");
  }
}

}  // namespace

int main(int argc, char** argv) {
  const int seeds = argc > 1 ? std::atoi(argv[1]) : 2;
  const int64_t triangles = argc > 2 ? std::atoll(argv[2]) : 100'000;
  const std::string what = argc > 3 ? argv[3] : "all";
  const fs::path work = fs::temp_directory_path() / "scanrig_clothed_bench";
  fs::create_directories(work);
  const auto data = testing::shared_data_dir();
  print_header();
  if (what == "all" || what == "synthetic") {
    synthetic("mannequin", "", seeds, triangles, work);
    if (data) {
      synthetic("makehuman", (*data / "base_model").string(), seeds, triangles, work);
    } else {
      std::printf("makehuman left out: ../shared/data is absent (set SCANRIG_SHARED_DATA)\n");
    }
  }
  if (what == "all" || what == "statues") {
    if (data) {
      statues(*data, work);
    } else {
      std::printf("statues left out: ../shared/data is absent (set SCANRIG_SHARED_DATA)\n");
    }
  }
  return 0;
}
