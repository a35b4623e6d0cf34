// The pipeline on a batch of synthetic subjects of both templates (acceptance): each
// subject (synth/, 5 mm detail, 250k triangles, no noise) is written to files and run through
// run_pipeline exactly as `scanrig run` runs it (decode, register, fit, map, reconstruct,
// evaluate), and the per-level errors of report.json are tabulated in the form of the paper's
// Tables 1-2: reconstruction -> scan mean and RMS per level, averaged over the subjects, with the
// worst subject beside them.
//
//   subjects_bench [COUNT=10] [TRIANGLES=250000]
//
// The makehuman rows need ../shared/data/base_model (or $SCANRIG_SHARED_DATA); they are left out
// with a message otherwise.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "model/template.h"
#include "pipeline/run.h"
#include "support/test_data.h"
#include "synth/synth.h"

using namespace scanrig;
using json = nlohmann::json;

namespace {

struct LevelStats {
  std::vector<double> mean_mm, rms_mm, back_mean_mm;
  int64_t triangles = 0;
};

int run_template(const std::string& name, const std::string& makehuman_dir, int count,
                 int64_t triangles, const std::filesystem::path& work) {
  StatusOr<Template> tmpl = load_template(name, makehuman_dir);
  if (!tmpl.ok()) {
    std::fprintf(stderr, "%s: %s\n", name.c_str(), std::string(tmpl.status().message()).c_str());
    return 1;
  }
  std::map<std::string, LevelStats> levels;
  std::vector<std::string> order;
  std::vector<double> seconds, fit_mean_mm;
  std::printf("\n%s (%d vertices): %d subjects of %lld triangles, 5 mm detail\n", name.c_str(),
              tmpl->mesh.vertex_count(), count, static_cast<long long>(triangles));
  std::printf("%5s %10s %12s %12s %12s %9s\n", "seed", "scan_tris", "fit_mean_mm", "L3_mean_mm",
              "L3_rms_mm", "run_s");
  for (int seed = 1; seed <= count; ++seed) {
    SynthSettings ss;
    ss.seed = static_cast<uint64_t>(seed);
    ss.target_triangles = triangles;
    ss.detail_amplitude_mm = 5;
    StatusOr<Subject> subject = make_subject(*tmpl, ss);
    if (!subject.ok()) {
      std::fprintf(stderr, "synth: %s\n", std::string(subject.status().message()).c_str());
      return 1;
    }
    const std::filesystem::path dir = work / (name + "_" + std::to_string(seed));
    if (Status s = write_subject(*subject, tmpl->skeleton, dir.string()); !s.ok()) {
      std::fprintf(stderr, "write: %s\n", std::string(s.message()).c_str());
      return 1;
    }
    PipelineRequest request;
    request.scan_path = (dir / "scan.drc").string();
    request.landmarks_path = (dir / "landmarks.json").string();
    request.template_name = name;
    request.makehuman_dir = makehuman_dir;
    request.out_dir = (dir / "out").string();
    request.last_stage = "evaluate";  // the pictures and the .glb are not what is measured
    const auto t0 = std::chrono::steady_clock::now();
    StatusOr<PipelineOutcome> outcome = run_pipeline(request, StageControl{});
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!outcome.ok()) {
      std::fprintf(stderr, "%s seed %d: %s\n", name.c_str(), seed,
                   std::string(outcome.status().message()).c_str());
      return 1;
    }
    std::ifstream in(dir / "out" / "report.json");
    const json report = json::parse(in);
    double l3_mean = 0, l3_rms = 0;
    for (const json& row : report.at("levels")) {
      const std::string level = row.at("level");
      if (!levels.count(level)) order.push_back(level);
      LevelStats& st = levels[level];
      st.triangles = row.at("triangles");
      const json& m = row.at("metrics");
      st.mean_mm.push_back(1e3 * m.at("forward").at("mean_m").get<double>());
      st.rms_mm.push_back(1e3 * m.at("forward").at("rms_m").get<double>());
      st.back_mean_mm.push_back(1e3 * m.at("backward").at("mean_m").get<double>());
      if (level == "L3") {
        l3_mean = st.mean_mm.back();
        l3_rms = st.rms_mm.back();
      }
    }
    const double fit_mm =
        1e3 * report.at("stages").at("fit").at("final_distances").at("mean_m").get<double>();
    fit_mean_mm.push_back(fit_mm);
    seconds.push_back(s);
    std::printf("%5d %10lld %12.3f %12.3f %12.3f %9.2f\n", seed,
                static_cast<long long>(subject->report.scan_triangles), fit_mm, l3_mean, l3_rms, s);
    std::filesystem::remove_all(dir);
  }
  auto avg = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? 0.0 : s / static_cast<double>(v.size());
  };
  auto worst = [](const std::vector<double>& v) {
    return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end());
  };
  std::printf(
      "\n| %s | triangles | mean (mm) | RMS (mm) | worst mean | worst RMS | back mean (mm) |\n"
      "|---|---|---|---|---|---|---|\n",
      name.c_str());
  for (const std::string& level : order) {
    const LevelStats& st = levels[level];
    std::printf("| %s | %lld | %.3f | %.3f | %.3f | %.3f | %.3f |\n", level.c_str(),
                static_cast<long long>(st.triangles), avg(st.mean_mm), avg(st.rms_mm),
                worst(st.mean_mm), worst(st.rms_mm), avg(st.back_mean_mm));
  }
  std::printf("(%zu subjects; fit vertex-to-scan mean %.3f mm; %.1f s per run on average)\n",
              seconds.size(), avg(fit_mean_mm), avg(seconds));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const int count = argc > 1 ? std::max(1, std::atoi(argv[1])) : 10;
  const int64_t triangles = argc > 2 ? std::atoll(argv[2]) : 250'000;
  const std::filesystem::path work =
      std::filesystem::temp_directory_path() / "scanrig_subjects_bench";
  std::filesystem::create_directories(work);
  int rc = run_template("mannequin", "", count, triangles, work);
  if (const auto data = testing::shared_data_dir()) {
    rc |= run_template("makehuman", (*data / "base_model").string(), count, triangles, work);
  } else {
    std::printf("\nmakehuman: skipped, ../shared/data is absent (set SCANRIG_SHARED_DATA)\n");
  }
  std::filesystem::remove_all(work);
  return rc;
}
