// StageTimer: the stage times a worker reports with Complete, from the runner's progress events.
#include <gtest/gtest.h>

#include "telemetry/metrics.h"
#include "worker/daemon/worker_metrics.h"

namespace scanrig::worker {
namespace {

using std::chrono::milliseconds;

TEST(StageTimer, EachStageLastsUntilTheNextOneStartsAndRepeatsAddUp) {
  const auto t0 = StageTimer::Clock::time_point{} + std::chrono::hours(1);
  StageTimer timer;
  timer.on_progress("decode", t0);
  timer.on_progress("decode", t0 + milliseconds(100));  // the same stage again: no new entry
  timer.on_progress("fit", t0 + milliseconds(250));
  timer.on_progress("map", t0 + milliseconds(1250));
  timer.on_progress("fit", t0 + milliseconds(1500));  // back to fit: adds to it
  const StageDurations d = timer.finish(t0 + milliseconds(2000));
  ASSERT_EQ(d.size(), 3u) << "decode, fit, map, in the order they first ran";
  EXPECT_EQ(d[0].first, "decode");
  EXPECT_NEAR(d[0].second, 0.25, 1e-9) << "decode: from its first event to fit's";
  EXPECT_EQ(d[1].first, "fit");
  EXPECT_NEAR(d[1].second, 1.0 + 0.5, 1e-9) << "fit: both of its spans";
  EXPECT_EQ(d[2].first, "map");
  EXPECT_NEAR(d[2].second, 0.25, 1e-9) << "map";
}

TEST(StageTimer, NoEventsNoStages) {
  StageTimer timer;
  EXPECT_TRUE(timer.finish(StageTimer::Clock::now()).empty()) << "nothing ran";
}

TEST(WorkerMetrics, StageHistogramsAreRendered) {
  telemetry::MetricsRegistry registry;
  WorkerMetrics metrics(registry);
  metrics.observe_stages({{"fit", 3.0}, {"map", 0.2}});
  const std::string text = registry.render();
  EXPECT_NE(text.find("scanrig_worker_stage_duration_seconds_bucket{stage=\"fit\",le=\"5\"} 1"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("scanrig_worker_stage_duration_seconds_bucket{stage=\"fit\",le=\"2.5\"} 0"),
            std::string::npos)
      << "3 s is above the 2.5 s bucket\n"
      << text;
  EXPECT_NE(text.find("scanrig_worker_attempts_total{outcome=\"succeeded\"} 0"), std::string::npos)
      << "every outcome's series exists from the start\n"
      << text;
}

}  // namespace
}  // namespace scanrig::worker
