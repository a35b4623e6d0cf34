// Whole-job speed (acceptance of `scanrig run`'s time): one synthetic subject (the mannequin,
// as `scanrig synth --seed SEED --triangles TRIANGLES` makes it) written to files and run
// through run_pipeline exactly as `scanrig run` runs it, every stage and artifact, RUNS times.
// Per run: wall time, the process's CPU time (user + sys, every thread) over the run, the
// pipeline's stage seconds from report.json, and the load average before the run (the figures
// of a shared machine mean little without it); then the medians. Peak RSS is the process's
// (the subject's synthesis included).
//
//   run_bench [RUNS=3] [TRIANGLES=500000] [SEED=21]
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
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
#include "synth/synth.h"

using namespace scanrig;
using json = nlohmann::json;

namespace {

double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  auto s = [](const timeval& t) { return static_cast<double>(t.tv_sec) + 1e-6 * t.tv_usec; };
  return s(u.ru_utime) + s(u.ru_stime);
}

double peak_rss_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}

std::string load_average() {
  std::ifstream in("/proc/loadavg");
  std::string one, five;
  in >> one >> five;
  return one + " " + five;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// A stage's own seconds in report.json (the stages report them under different names).
double stage_seconds(const json& stages, const std::string& stage) {
  if (!stages.contains(stage)) return 0;
  const json& s = stages.at(stage);
  for (const char* key : {"seconds", "total_seconds", "seconds_total"}) {
    if (s.contains(key)) return s.at(key).get<double>();
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const int runs = argc > 1 ? std::atoi(argv[1]) : 3;
  const int64_t triangles = argc > 2 ? std::atoll(argv[2]) : 500'000;
  const uint64_t seed = argc > 3 ? std::strtoull(argv[3], nullptr, 10) : 21;
  if (runs < 1 || triangles < 1000) {
    std::fprintf(stderr, "usage: run_bench [RUNS=3] [TRIANGLES=500000] [SEED=21]\n");
    return 2;
  }
  StatusOr<Template> tmpl = load_template("mannequin");
  if (!tmpl.ok()) {
    std::fprintf(stderr, "mannequin: %s\n", std::string(tmpl.status().message()).c_str());
    return 1;
  }
  SynthSettings ss;
  ss.seed = seed;
  ss.target_triangles = triangles;
  StatusOr<Subject> subject = make_subject(*tmpl, ss);
  if (!subject.ok()) {
    std::fprintf(stderr, "synth: %s\n", std::string(subject.status().message()).c_str());
    return 1;
  }
  const std::filesystem::path work =
      std::filesystem::temp_directory_path() / ("scanrig-run-bench-" + std::to_string(getpid()));
  if (Status s = write_subject(*subject, tmpl->skeleton, (work / "subject").string()); !s.ok()) {
    std::fprintf(stderr, "write: %s\n", std::string(s.message()).c_str());
    return 1;
  }
  std::printf("subject: mannequin, seed %llu, %lld scan triangles; %d runs of every stage\n\n",
              static_cast<unsigned long long>(seed),
              static_cast<long long>(subject->report.scan_triangles), runs);
  const std::vector<std::string> stages = {"decode", "fit", "map", "export"};
  std::printf("| run | load (1, 5 min) | wall s | CPU s (user + sys) |");
  for (const std::string& s : stages) std::printf(" %s s |", s.c_str());
  std::printf(" the rest s |\n|---|---|---|---|");
  for (size_t i = 0; i <= stages.size(); ++i) std::printf("---|");
  std::printf("\n");
  std::vector<double> walls, cpus;
  for (int run = 1; run <= runs; ++run) {
    PipelineRequest request;
    request.scan_path = (work / "subject" / "scan.drc").string();
    request.landmarks_path = (work / "subject" / "landmarks.json").string();
    request.template_name = "mannequin";
    request.out_dir = (work / ("out" + std::to_string(run))).string();
    const std::string load = load_average();
    const double cpu0 = cpu_seconds();
    const auto t0 = std::chrono::steady_clock::now();
    StatusOr<PipelineOutcome> outcome = run_pipeline(request, StageControl{});
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double cpu = cpu_seconds() - cpu0;
    if (!outcome.ok()) {
      std::fprintf(stderr, "run %d: %s\n", run, std::string(outcome.status().message()).c_str());
      return 1;
    }
    std::ifstream in(std::filesystem::path(request.out_dir) / "report.json");
    const json report = json::parse(in);
    const json& st = report.at("stages");
    double staged = 0;
    std::printf("| %d | %s | %.2f | %.2f |", run, load.c_str(), wall, cpu);
    for (const std::string& s : stages) {
      const double seconds = stage_seconds(st, s);
      staged += seconds;
      std::printf(" %.2f |", seconds);
    }
    // The rest of the run: register (milliseconds), the levels and their evaluation with the
    // adaptive mesh beside them, the report (export's seconds include its pictures of the
    // levels, rendered during reconstruct).
    std::printf(" %.2f |\n", report.at("total_seconds").get<double>() - staged);
    std::fflush(stdout);
    walls.push_back(wall);
    cpus.push_back(cpu);
    std::filesystem::remove_all(request.out_dir);
  }
  std::printf("\nmedian: %.2f s wall, %.2f s CPU; peak RSS %.0f MB; load after: %s\n",
              median(walls), median(cpus), peak_rss_mb(), load_average().c_str());
  std::filesystem::remove_all(work);
  return 0;
}
