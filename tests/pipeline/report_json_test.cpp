#include "pipeline/report_json.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "register/register.h"
#include "register/register_support.h"

namespace scanrig {
namespace {

// report.json's registration section: residuals, solver outcome, timings, pose by name.
TEST(ReportJson, RegistrationCarriesResidualsAndPose) {
  const Template t = testing::make_fixture_template();
  const auto subject = testing::make_subject(t, 12);
  const auto r = register_to_landmarks(t, subject.landmarks);
  ASSERT_TRUE(r.ok()) << std::string(r.status().message());
  const std::string json = to_json(r->report).dump() + to_json(r->pose, t.skeleton).dump();
  for (const char* key : {"\"joint_rms_mm\"", "\"termination\"", "\"l_elbow.flexion\"",
                          "\"upper_arm\"", "\"residual_mm\"", "\"fdp_9.3\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << "report JSON lacks " << key;
  }
  EXPECT_FALSE(r->report.termination.empty()) << "termination reason recorded";
  EXPECT_GT(r->report.iterations, 0) << "iterations recorded";
  EXPECT_GT(r->report.time_total_ms, 0) << "timing recorded";
}

}  // namespace
}  // namespace scanrig
