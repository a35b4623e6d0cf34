// The web page (web/, docs/http_api.md "The web page") in Debian's headless Chromium, driven by
// puppeteer-core (tests/integration/web_page.js), against a real front end and two workers on
// 127.0.0.1: a synthetic subject is chosen in the page (as .obj and .drc, then submitted as
// .ply), every joint of the vocabulary placed by mouse clicks at its projections (from the side
// too for the three the page asks to see from there), submitted and followed to
// SUCCEEDED; the view page draws the avatar, switches levels, plays the walk clip the service
// exported in each level's file, shows the heat map, the error
// table and plot and the downloads, with no console error. Registration from the clicked rays is
// compared with registration from the subject's exact joints. Screenshots are kept in
// build/test-outputs/web_page/.
#include <gtest/gtest.h>
#include <httplib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "core/file_io.h"
#include "integration/service_cluster.h"

namespace scanrig::testing {
namespace {

namespace fs = std::filesystem;
namespace v1 = scanrig::v1;
using nlohmann::json;

std::string browser_missing() {
  for (const char* tool : {"chromium", "node", "npm"}) {
    if (run_shell(std::string("command -v ") + tool + " > /dev/null 2>&1") != 0) {
      return std::string(tool) + " is not installed (deploy/install-deps.sh installs it)";
    }
  }
  return "";
}

json read_json(const std::string& path) {
  auto text = read_file(path);
  EXPECT_TRUE(text.ok()) << path;
  return text.ok() ? json::parse(*text, nullptr, false) : json();
}

// Each landmark's registered model position (report.json, stages.register.landmarks).
std::map<std::string, std::vector<double>> registered(const json& report) {
  std::map<std::string, std::vector<double>> out;
  for (const json& l : report["stages"]["register"]["landmarks"]) {
    out[l["name"]] = l["model_m"].get<std::vector<double>>();
  }
  return out;
}

TEST(WebPage, SubmitThroughTheBrowserAndViewTheAvatar) {
  if (const std::string missing = browser_missing(); !missing.empty()) GTEST_SKIP() << missing;
  const std::string tools = std::string(SCANRIG_BINARY_DIR) + "/tools/threejs";
  const std::string source = SCANRIG_SOURCE_DIR;
  ASSERT_EQ(run_shell("SCANRIG_THREEJS_DIR='" + tools + "' bash '" + source +
                      "/deploy/threejs-load.sh' --install-only"),
            0)
      << "the pinned three.js and puppeteer-core could not be installed into " << tools;
  const fs::path out = fs::path(SCANRIG_BINARY_DIR) / "test-outputs" / "web_page";
  fs::remove_all(out);
  fs::create_directories(out);

  ClusterOptions options;
  options.http = true;
  options.http_web_dir = source + "/web";
  options.http_three_dir = tools + "/node_modules/three";
  options.lease_ttl_ms = 20'000;
  options.heartbeat_interval_ms = 2000;
  Cluster c(options);
  c.start_server();
  c.start_worker(0);
  c.start_worker(1);
  const std::string subject = c.dir() + "/subject";
  const CliResult synth = c.cli({"synth", "--seed", "7", "--triangles", "25000", "--out", subject});
  ASSERT_EQ(synth.exit_code, 0) << synth.err;

  // Levels 0-3: what the view page shows (level 4 would double the job's time).
  const std::string page_cmd = "NODE_PATH='" + tools + "/node_modules' node '" + source +
                               "/tests/integration/web_page.js' submit 'http://" +
                               c.http_address() + "' " + c.client_token() + " '" + subject +
                               "/scan.ply' '" + subject + "/landmarks.json' '" + out.string() +
                               "' '{\"max_level\": 3}' > '" + (out / "report.json").string() + "'";
  ASSERT_EQ(run_shell(page_cmd), 0) << "web_page.js could not run";
  const json r = read_json((out / "report.json").string());
  ASSERT_TRUE(r.is_object());
  std::printf("web page report (screenshots beside it): %s\n", (out / "report.json").c_str());
  ASSERT_FALSE(r.contains("error")) << r["error"];
  EXPECT_TRUE(r["console"].empty()) << "console errors or warnings: " << r["console"].dump(1);

  // The scan read from each format the page takes: the same surface.
  for (const char* format : {"obj", "drc"}) {
    EXPECT_NE(r["formats"][format].get<std::string>().find("12502 vertices, 25000 triangles"),
              std::string::npos)
        << format << ": " << r["formats"][format];
  }
  EXPECT_NE(r["scan_status"].get<std::string>().find("12502 vertices, 25000 triangles"),
            std::string::npos)
      << r["scan_status"];
  // Submit: every joint placed by a click, the required ones enforced, the job done.
  EXPECT_EQ(r["clicked"].size(), 17u) << r["clicked"].dump() << " missed " << r["missed"].dump();
  EXPECT_EQ(r["side_views"], json::parse(R"(["vl1", "l_sternoclavicular", "r_sternoclavicular"])"));
  EXPECT_TRUE(r["submit_enabled"]);
  ASSERT_EQ(r["state"], "JOB_STATE_SUCCEEDED") << r["job_status"];
  // The upload resumed after its first piece was cut: the whole scan arrived.
  EXPECT_NE(r.value("dropped_patch", ""), "") << "no upload piece was dropped";
  EXPECT_EQ(r["upload_status"], "0.30 of 0.30 MB");
  std::printf("job through the page: %.1f s from submit to SUCCEEDED\n",
              r["job_seconds"].get<double>());

  // View: the avatar drawn inside its bounds at each level, more triangles each level up.
  int64_t previous_triangles = 0;
  for (const char* level : {"L0", "L1", "L2", "L3"}) {
    const json& l = r["levels"][level];
    std::printf("%s: %s, %lld triangles drawn, %lld silhouette pixels, %.3f of its box\n", level,
                l["status"].get<std::string>().c_str(),
                static_cast<long long>(l["triangles"].get<int64_t>()),
                static_cast<long long>(l["silhouette_pixels"].get<int64_t>()),
                l["box_fill"].get<double>());
    EXPECT_NE(l["status"].get<std::string>().find("playing its clip \"walk\""), std::string::npos)
        << level << " does not play the service's walk: " << l["status"];
    EXPECT_GT(l["triangles"].get<int64_t>(), previous_triangles) << level;
    previous_triangles = l["triangles"].get<int64_t>();
    // An A-pose figure fills about a fifth of its box; nothing drawn outside it.
    EXPECT_GT(l["box_fill"].get<double>(), 0.1) << level;
    EXPECT_LT(l["outside_pixels"].get<int64_t>(), l["silhouette_pixels"].get<int64_t>() / 100)
        << level;
    EXPECT_GT(l["silhouette_pixels"].get<int64_t>(), 10'000) << level;
  }
  // The clip avatar_L1 carries, two frames 0.3 s apart.
  EXPECT_GT(r["walk_changed_samples"].get<int>(), r["walk_samples"].get<int>() / 200)
      << "two frames of the walk 0.3 s apart look the same";
  // The heat map is drawn in its colours (the avatar in greys), at level 3's triangle count.
  const json& heat = r["heat_map"];
  EXPECT_EQ(heat["triangles"], r["levels"]["L3"]["triangles"]);
  EXPECT_GT(heat["coloured_pixels"].get<int64_t>(), heat["silhouette_pixels"].get<int64_t>() / 2);
  EXPECT_LT(r["avatar_coloured_pixels"].get<int64_t>(),
            r["levels"]["L1"]["silhouette_pixels"].get<int64_t>() / 20);
  EXPECT_NE(std::find(r["jobs_listed"].begin(), r["jobs_listed"].end(), r["job_id"]),
            r["jobs_listed"].end())
      << "the jobs page does not list the job";
  EXPECT_GE(r["error_rows"].get<int>(), 4);
  EXPECT_EQ(r["plot_lines"].get<int>(), 4) << "mean and RMS in both directions";
  const v1::Job job = c.get_job(r["job_id"].get<std::string>());
  EXPECT_EQ(r["downloads"].size(), static_cast<size_t>(job.artifacts_size()));
  // One download through its button: the bytes the API lists for it.
  const json& downloaded = r["downloaded"];
  ASSERT_FALSE(downloaded.contains("error")) << downloaded.dump();
  const auto listed =
      std::find_if(job.artifacts().begin(), job.artifacts().end(),
                   [&](const v1::Artifact& a) { return a.name() == downloaded["name"]; });
  ASSERT_NE(listed, job.artifacts().end()) << downloaded.dump();
  EXPECT_EQ(downloaded["size"].get<int64_t>(), listed->size());
  EXPECT_EQ(downloaded["sha256"], listed->sha256());
  std::printf("downloaded %s through the page: %lld bytes, sha256 %s\n", listed->name().c_str(),
              static_cast<long long>(downloaded["size"].get<int64_t>()),
              downloaded["sha256"].get<std::string>().c_str());

  // Registration from the page's rays against the same joints given exactly.
  json exact = {{"units", "m"}, {"points", json::object()}};
  const json truth = read_json(subject + "/landmarks.json");
  for (const json& name : r["clicked"]) exact["points"][name] = truth["points"][name];
  ASSERT_TRUE(write_file(c.dir() + "/exact.json", exact.dump()).ok());
  const CliResult run =
      c.cli({"run", subject + "/scan.ply", "--landmarks", c.dir() + "/exact.json", "--template",
             "mannequin", "--until", "register", "--out", c.dir() + "/exact"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  httplib::Client h("http://" + c.http_address());
  auto report = h.Get("/v1/jobs/" + r["job_id"].get<std::string>() + "/artifacts/report.json",
                      {{"Authorization", "Bearer " + c.client_token()}});
  ASSERT_TRUE(report && report->status == 200);
  const auto from_rays = registered(json::parse(report->body));
  const auto from_points = registered(read_json(c.dir() + "/exact/report.json"));
  double sum_sq = 0;
  int joints = 0;
  for (const auto& [name, p] : from_points) {
    ASSERT_TRUE(from_rays.count(name)) << name;
    const auto& q = from_rays.at(name);
    const double d_sq =
        std::pow(p[0] - q[0], 2) + std::pow(p[1] - q[1], 2) + std::pow(p[2] - q[2], 2);
    std::printf("  %-20s %5.1f mm\n", name.c_str(), 1000 * std::sqrt(d_sq));
    sum_sq += d_sq;
    ++joints;
  }
  const double rms_mm = 1000 * std::sqrt(sum_sq / std::max(joints, 1));
  std::printf("registered joints, clicked rays vs exact points: RMS %.2f mm over %d joints\n",
              rms_mm, joints);
  RecordProperty("ray_vs_exact_joint_rms_mm", std::to_string(rms_mm));
  EXPECT_EQ(joints, 17);
  EXPECT_LT(rms_mm, 10.0);
}

}  // namespace
}  // namespace scanrig::testing
