// Pipeline acceptance in the test suite: one 250k-triangle synthetic subject with 5 mm detail per
// template through the whole run_pipeline, at production map resolution (2048^2) and metric
// sampling; the level-3 reconstruction -> scan error must be within the targets (mean <= 0.3 mm,
// RMS <= 0.8 mm) and every level must improve on the one before. The 10-subject table is
// tests/bench/subjects_bench.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "model/template.h"
#include "pipeline/run.h"
#include "support/test_data.h"
#include "synth/synth.h"

namespace scanrig {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

void check_levels(const Template& tmpl, const std::string& makehuman_dir, uint64_t seed) {
  const fs::path dir = fs::temp_directory_path() /
                       ("scanrig_subject_levels_" + tmpl.name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  SynthSettings ss;
  ss.seed = seed;
  ss.target_triangles = 250'000;
  ss.detail_amplitude_mm = 5;
  StatusOr<Subject> subject = make_subject(tmpl, ss);
  ASSERT_TRUE(subject.ok()) << subject.status();
  ASSERT_TRUE(write_subject(*subject, tmpl.skeleton, dir.string()).ok());

  PipelineRequest request;
  request.scan_path = (dir / "scan.drc").string();
  request.landmarks_path = (dir / "landmarks.json").string();
  request.template_name = tmpl.name;
  request.makehuman_dir = makehuman_dir;
  request.out_dir = (dir / "out").string();
  request.last_stage = "evaluate";
  // Level 4 and the adaptive mesh are not what is asserted; they would double the run.
  request.settings_json = R"({"max_level": 3, "adaptive": {"enabled": false}})";
  StatusOr<PipelineOutcome> outcome = run_pipeline(request, StageControl{});
  ASSERT_TRUE(outcome.ok()) << outcome.status();

  std::ifstream in(dir / "out" / "report.json");
  const json report = json::parse(in);
  double previous_mean = 1e9;
  int rows = 0;
  for (const json& row : report.at("levels")) {
    const std::string level = row.at("level");
    const double mean_mm = 1e3 * row.at("metrics").at("forward").at("mean_m").get<double>();
    const double rms_mm = 1e3 * row.at("metrics").at("forward").at("rms_m").get<double>();
    std::printf("%s seed %llu %s: mean %.3f mm, RMS %.3f mm\n", tmpl.name.c_str(),
                static_cast<unsigned long long>(seed), level.c_str(), mean_mm, rms_mm);
    EXPECT_LT(mean_mm, previous_mean)
        << tmpl.name << " " << level << " must improve on the level below";
    previous_mean = mean_mm;
    if (level == "L3") {
      EXPECT_LE(mean_mm, 0.3) << tmpl.name << ": level-3 mean error target";
      EXPECT_LE(rms_mm, 0.8) << tmpl.name << ": level-3 RMS error target";
    }
    ++rows;
  }
  EXPECT_EQ(rows, 4) << "levels 0-3";
  fs::remove_all(dir);
}

TEST(SubjectLevels, MannequinLevel3WithinTarget) {
  StatusOr<Template> tmpl = load_template("mannequin");
  ASSERT_TRUE(tmpl.ok()) << tmpl.status();
  check_levels(*tmpl, "", 3);
}

TEST(SubjectLevels, MakehumanLevel3WithinTarget) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  const std::string mh = (data / "base_model").string();
  StatusOr<Template> tmpl = load_template("makehuman", mh);
  ASSERT_TRUE(tmpl.ok()) << tmpl.status();
  check_levels(*tmpl, mh, 3);
}

}  // namespace
}  // namespace scanrig
