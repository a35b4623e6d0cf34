// Scans whose cost must stay bounded by their size. The two Draco files in data/ are a clean
// 20k-triangle synthetic subject (`scanrig synth --seed 5 --triangles 20000`) with bytes
// changed that still decode: far_outliers_20k.drc (8 bytes) throws vertices metres away, and
// before the extent check ran for more than 300 s instead of a few; spurious_triangles_20k.drc
// (2 bytes) joins far-apart vertices into 168 long triangles. And the setting that ends a job
// whose fit is poor before it pays for the map, the levels and the export.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "model/template.h"
#include "pipeline/pipeline_support.h"
#include "pipeline/run.h"

namespace scanrig {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const fs::path kData = fs::path(SCANRIG_TEST_SOURCE_DIR) / "data";

json report_of(const fs::path& out) { return testing::read_json_file(out / "report.json"); }

PipelineRequest request_for(const fs::path& scan, const fs::path& landmarks, const fs::path& out) {
  PipelineRequest request;
  request.scan_path = scan.string();
  request.landmarks_path = landmarks.string();
  request.out_dir = out.string();
  return request;
}

fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("scanrig_hostile_" + name);
  fs::remove_all(dir);
  return dir;
}

TEST(HostileScan, FarOutliersAreRefusedAtDecodeInAFractionOfASecond) {
  const PipelineRequest request = request_for(
      kData / "far_outliers_20k.drc", kData / "mutated_20k.landmarks.json", fresh_dir("far"));
  const auto start = std::chrono::steady_clock::now();
  const auto outcome = run_pipeline(request, {});
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_FALSE(outcome.ok());
  EXPECT_EQ(outcome.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(outcome.status().message()).find("not one compact subject"),
            std::string::npos)
      << outcome.status();
  // Loose on purpose (a loaded CI machine): the exact figure is tests/bench's business.
  EXPECT_LT(seconds, 30.0) << "refused at decode, not after every stage";
}

TEST(HostileScan, SpuriousTrianglesAreCutAndReportedAndTheFitIsGood) {
  const fs::path out = fresh_dir("spurious");
  PipelineRequest request =
      request_for(kData / "spurious_triangles_20k.drc", kData / "mutated_20k.landmarks.json", out);
  request.last_stage = "fit";
  const auto outcome = run_pipeline(request, {});
  ASSERT_TRUE(outcome.ok()) << outcome.status();
  const json report = report_of(out);
  const json& extent = report["stages"]["decode"]["extent"];
  EXPECT_EQ(extent["far_outlier_vertices"], 0);
  EXPECT_GT(extent["spurious_triangles"].get<int>(), 100) << extent.dump();
  EXPECT_LT(extent["spurious_triangles"].get<int>(), 200) << "only the long ones: " << extent;
  EXPECT_EQ(report["stages"]["decode"]["triangles"].get<int>(),
            20000 - extent["removed_triangles"].get<int>())
      << "the decode stage reports the scan the stages use: the file's 20000 less the cut";
  EXPECT_NE(outcome->summary.find("over-long edge"), std::string::npos) << outcome->summary;
  EXPECT_FALSE(report["stages"]["fit"]["poor_fit"].get<bool>()) << report["stages"]["fit"].dump();
}

TEST(HostileScan, APoorFitEndsTheJobAfterTheFitWhenTheSettingAsks) {
  const fs::path dir = fresh_dir("poor");
  const auto tmpl = load_template("mannequin");
  ASSERT_TRUE(tmpl.ok()) << tmpl.status();
  testing::write_small_subject(*tmpl, dir / "subject", 4);
  PipelineRequest request =
      request_for(dir / "subject" / "scan.drc", dir / "subject" / "landmarks.json", dir / "out");
  // Any fit is "poor" against a 10 micrometre bound: what matters is what follows.
  request.settings_json =
      R"({"fit": {"poor_fit_distance_m": 1e-5}, "verdict": {"stop_after_poor_fit": true}})";
  const auto outcome = run_pipeline(request, {});
  ASSERT_FALSE(outcome.ok());
  EXPECT_EQ(outcome.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(std::string(outcome.status().message()).find("stopped after the fit"),
            std::string::npos)
      << outcome.status();
  const json report = report_of(dir / "out");
  EXPECT_TRUE(report["poor_fit"].get<bool>());
  EXPECT_FALSE(report["stages"].contains("map")) << "nothing was paid for after the fit";
  EXPECT_FALSE(fs::exists(dir / "out" / "level0.ply"));

  // The same subject without the setting goes on through every stage (the default).
  request.settings_json = R"({"fit": {"poor_fit_distance_m": 1e-5}})";
  request.out_dir = (dir / "out_default").string();
  request.last_stage = "map";
  const auto going_on = run_pipeline(request, {});
  ASSERT_TRUE(going_on.ok()) << going_on.status();
  EXPECT_TRUE(report_of(dir / "out_default")["stages"].contains("map"));
}

}  // namespace
}  // namespace scanrig
