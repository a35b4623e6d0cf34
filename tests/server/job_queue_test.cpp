// JobQueue over each real store (SQLite, PostgreSQL) with a ManualClock: the queue's rules
// without a network.
#include <gtest/gtest.h>

#include <filesystem>

#include "proto/contract/sha256.h"
#include "server/job_queue.h"
#include "server/limits.h"
#include "server/sqlite_job_store.h"
#include "stores_under_test.h"

namespace scanrig::service {
namespace {

namespace fs = std::filesystem;

class JobQueueTest : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("scanrig-queue-" + random_hex(6));
    fs::create_directories(dir_);
    std::string skip;
    owned_ = open_fresh_store(GetParam(), dir_, &skip);
    if (!owned_) GTEST_SKIP() << skip;
    settings_.lease_ttl_ms = 5000;
    settings_.heartbeat_interval_ms = 1000;
    settings_.max_attempts = 3;
    settings_.retry_base_ms = 1000;
    settings_.retry_cap_ms = 8000;
    queue_ = std::make_unique<JobQueue>(*owned_, clock_, settings_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  SubmitSpec spec(const std::string& key = "") {
    SubmitSpec s;
    s.template_name = "mannequin";
    s.landmarks_json = R"({"points": {"l_elbow": [0, 1, 0]}})";
    s.scan_digest = sha256_of("scan");
    s.scan_size = 4;
    s.idempotency_key = key;
    return s;
  }
  Lease lease_now() {
    auto l = queue_->lease(WorkerId("w"), 0);
    EXPECT_TRUE(l.ok() && l->has_value()) << "a job is available to lease";
    return l.ok() && l->has_value() ? **l : Lease{};
  }

  fs::path dir_;
  std::unique_ptr<JobStore> owned_;
  ManualClock clock_;
  QueueSettings settings_;
  std::unique_ptr<JobQueue> queue_;
  Principal alice_{TenantId("alice"), Role::kClient};
  Principal bob_{TenantId("bob"), Role::kClient};
};

INSTANTIATE_TEST_SUITE_P(Stores, JobQueueTest, StoreKinds(), StoreKindName);

TEST_P(JobQueueTest, DefaultsAreValid) {
  EXPECT_TRUE(QueueSettings{}.validate().ok()) << "default queue settings";
  EXPECT_TRUE(ServiceLimits{}.validate().ok()) << "default limits";
}

TEST_P(JobQueueTest, LeaseCompleteAndRepeatedComplete) {
  auto made = queue_->submit(alice_, spec());
  ASSERT_TRUE(made.ok());
  const Lease l = lease_now();
  EXPECT_EQ(l.job.attempt, 1) << "first lease is attempt 1";
  auto none = queue_->lease(WorkerId("w2"), 0);
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->has_value()) << "a leased job is not leased twice";
  ASSERT_TRUE(
      queue_->add_artifact(l.job.id, l.job.lease_token, {"report.json", 2, sha256_of("{}")}).ok());
  auto done = queue_->complete(l.job.id, l.job.lease_token, {"report.json"}, {});
  ASSERT_TRUE(done.ok()) << done.status();
  EXPECT_EQ(done->state, JobState::kSucceeded) << "complete -> SUCCEEDED";
  auto again = queue_->complete(l.job.id, l.job.lease_token, {"report.json"}, {});
  EXPECT_TRUE(again.ok()) << "a repeated complete with the same token is OK";
  auto log = owned_->transitions(l.job.id);
  ASSERT_TRUE(log.ok());
  int succeeded = 0;
  for (const auto& t : *log) succeeded += t.to == JobState::kSucceeded;
  EXPECT_EQ(succeeded, 1) << "exactly one accepted completion";
}

TEST_P(JobQueueTest, ExpiredLeaseIsRequeuedWithBackoffAndTheOldTokenIsStale) {
  ASSERT_TRUE(queue_->submit(alice_, spec()).ok());
  const Lease first = lease_now();
  clock_.advance_ms(settings_.lease_ttl_ms + 1);
  auto swept = queue_->sweep_expired();
  ASSERT_TRUE(swept.ok());
  EXPECT_EQ(*swept, 1) << "the expired lease is ended";
  auto job = queue_->get(alice_, first.job.id);
  ASSERT_TRUE(job.ok());
  EXPECT_EQ(job->state, JobState::kQueued) << "back in the queue";
  const int64_t delay = job->not_before_ms - clock_.now_ms();
  EXPECT_GE(delay, settings_.retry_base_ms / 2) << "backoff at least half the base";
  EXPECT_LE(delay, settings_.retry_base_ms) << "backoff at most the base after attempt 1";
  auto early = queue_->lease(WorkerId("w"), 0);
  ASSERT_TRUE(early.ok());
  EXPECT_FALSE(early->has_value()) << "not leased during the backoff";
  clock_.advance_ms(delay);
  const Lease second = lease_now();
  EXPECT_EQ(second.job.attempt, 2) << "attempt 2";
  EXPECT_NE(second.job.lease_token, first.job.lease_token) << "a new fencing token";
  EXPECT_EQ(queue_->heartbeat(first.job.id, first.job.lease_token, {}).status().code(),
            absl::StatusCode::kFailedPrecondition)
      << "stale heartbeat";
  EXPECT_EQ(queue_->complete(first.job.id, first.job.lease_token, {}, {}).status().code(),
            absl::StatusCode::kFailedPrecondition)
      << "stale complete";
  EXPECT_EQ(
      queue_->add_artifact(first.job.id, first.job.lease_token, {"a", 1, sha256_of("a")}).code(),
      absl::StatusCode::kFailedPrecondition)
      << "stale upload";
  EXPECT_TRUE(queue_->heartbeat(second.job.id, second.job.lease_token, {"fit", 0.5, ""}).ok())
      << "the current token works";
}

TEST_P(JobQueueTest, CountersCountEachSubmitLeaseAndAttemptEndOnce) {
  ASSERT_TRUE(queue_->submit(alice_, spec("k")).ok());
  ASSERT_TRUE(queue_->submit(alice_, spec("k")).ok()) << "the idempotent repeat";
  ASSERT_TRUE(queue_->submit(alice_, spec()).ok());
  ASSERT_TRUE(queue_->submit(alice_, spec()).ok());
  // Attempt 1 of job A succeeds, attempt 1 of job B fails retryably, its lease of attempt 2
  // expires and a second front end (another queue on the same store) finds nothing left to
  // rescue after the first swept it.
  const Lease a = lease_now();
  ASSERT_TRUE(queue_->add_artifact(a.job.id, a.job.lease_token, {"r", 1, sha256_of("r")}).ok());
  ASSERT_TRUE(queue_->complete(a.job.id, a.job.lease_token, {"r"}, {}).ok());
  ASSERT_TRUE(queue_->complete(a.job.id, a.job.lease_token, {"r"}, {}).ok()) << "repeated";
  const Lease b = lease_now();
  ASSERT_TRUE(queue_->fail(b.job.id, b.job.lease_token, {"UNAVAILABLE", "flaky", true}).ok());
  clock_.advance_ms(settings_.retry_cap_ms);
  const Lease b2 = lease_now();
  EXPECT_EQ(b2.job.id, b.job.id) << "the failed job is retried first (the older one)";
  clock_.advance_ms(settings_.lease_ttl_ms + 1);
  JobQueue other(*owned_, clock_, settings_);
  ASSERT_TRUE(queue_->sweep_expired().ok());
  ASSERT_TRUE(other.sweep_expired().ok());
  const Lease c = lease_now();
  ASSERT_TRUE(queue_->fail(c.job.id, c.job.lease_token, {"INVALID_ARGUMENT", "bad", false}).ok());
  ASSERT_TRUE(queue_->submit(alice_, spec()).ok());
  ASSERT_TRUE(queue_->cancel(alice_, c.job.id).ok()) << "cancelling a FAILED job changes nothing";

  const QueueCounters n = queue_->counters();
  EXPECT_EQ(n.submitted, 4u) << "four jobs created";
  EXPECT_EQ(n.deduplicated, 1u) << "one repeat answered with its job";
  EXPECT_EQ(n.leases, 4u) << "A, B twice, and the third job";
  EXPECT_EQ(n.succeeded, 1u) << "the repeated Complete is not a second success";
  EXPECT_EQ(n.failed_retried, 2u) << "B's failure and its expired lease queued it again";
  EXPECT_EQ(n.failed_final, 1u) << "the non-retryable failure";
  EXPECT_EQ(n.lease_expiries, 1u) << "one expired lease, ended by this front end";
  EXPECT_EQ(n.lease_rescues, 1u) << "and its job queued again";
  EXPECT_EQ(n.cancelled, 0u) << "nothing was cancelled";
  EXPECT_EQ(other.counters().lease_expiries, 0u) << "the other front end ended nothing";
  EXPECT_EQ(n.leases, n.succeeded + n.failed_retried + n.failed_final)
      << "every attempt started ended one way";
}

TEST_P(JobQueueTest, RetryableFailuresEndFailedAfterMaxAttempts) {
  ASSERT_TRUE(queue_->submit(alice_, spec()).ok());
  for (int attempt = 1; attempt <= settings_.max_attempts; ++attempt) {
    const Lease l = lease_now();
    ASSERT_EQ(l.job.attempt, attempt);
    auto state =
        queue_->fail(l.job.id, l.job.lease_token, {"INTERNAL", "child killed by SIGKILL", true});
    ASSERT_TRUE(state.ok());
    if (attempt < settings_.max_attempts) {
      EXPECT_EQ(*state, JobState::kQueued) << "retried while attempts remain";
      clock_.advance_ms(settings_.retry_cap_ms);
    } else {
      EXPECT_EQ(*state, JobState::kFailed) << "FAILED after max_attempts";
    }
  }
}

TEST_P(JobQueueTest, BadInputFailsAtOnce) {
  ASSERT_TRUE(queue_->submit(alice_, spec()).ok());
  const Lease l = lease_now();
  auto state =
      queue_->fail(l.job.id, l.job.lease_token, {"INVALID_ARGUMENT", "Draco: corrupt", true});
  ASSERT_TRUE(state.ok());
  EXPECT_EQ(*state, JobState::kFailed) << "INVALID_ARGUMENT is never retried";
}

TEST_P(JobQueueTest, CancelQueuedAndRunning) {
  auto queued = queue_->submit(alice_, spec("q"));
  ASSERT_TRUE(queued.ok());
  auto c1 = queue_->cancel(alice_, queued->job.id);
  ASSERT_TRUE(c1.ok());
  EXPECT_EQ(c1->job.state, JobState::kCancelled) << "queued -> CANCELLED";
  auto none = queue_->lease(WorkerId("w"), 0);
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->has_value()) << "a cancelled job is never leased";
  ASSERT_TRUE(queue_->submit(alice_, spec("r")).ok());
  const Lease l = lease_now();
  ASSERT_TRUE(queue_->cancel(alice_, l.job.id).ok());
  auto hb = queue_->heartbeat(l.job.id, l.job.lease_token, {});
  ASSERT_TRUE(hb.ok());
  EXPECT_TRUE(hb->cancelled) << "the worker learns of the cancel from its heartbeat";
  EXPECT_FALSE(queue_->complete(l.job.id, l.job.lease_token, {}, {}).ok())
      << "a cancelled job cannot complete";
  auto again = queue_->cancel(alice_, l.job.id);
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(again->was_terminal) << "cancel of a terminal job changes nothing";
}

TEST_P(JobQueueTest, IdempotencyAndTenantIsolation) {
  auto a = queue_->submit(alice_, spec("k"));
  auto b = queue_->submit(alice_, spec("k"));
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->job.id, b->job.id) << "same key, same job";
  EXPECT_TRUE(b->deduplicated) << "the retry is reported as deduplicated";
  SubmitSpec different = spec("k");
  different.settings_json = R"({"fit": {}})";
  EXPECT_EQ(queue_->submit(alice_, different).status().code(), absl::StatusCode::kAlreadyExists)
      << "same key, different payload";
  EXPECT_EQ(queue_->find_idempotent(alice_, different).status().code(),
            absl::StatusCode::kAlreadyExists)
      << "detected before the upload too";
  auto bobs = queue_->submit(bob_, spec("k"));
  ASSERT_TRUE(bobs.ok());
  EXPECT_NE(bobs->job.id, a->job.id) << "keys are per tenant";
  EXPECT_EQ(queue_->get(bob_, a->job.id).status().code(), absl::StatusCode::kNotFound)
      << "another tenant's job is NOT_FOUND";
  EXPECT_EQ(queue_->cancel(bob_, a->job.id).status().code(), absl::StatusCode::kNotFound)
      << "and cannot be cancelled";
  std::string next;
  auto list = queue_->list(bob_, std::nullopt, 0, "", &next);
  ASSERT_TRUE(list.ok());
  EXPECT_EQ(list->size(), 1u) << "list shows only the caller's jobs";
  EXPECT_TRUE(queue_->get(Principal{TenantId("ops"), Role::kOperator}, a->job.id).ok())
      << "operators see every tenant";
}

TEST(SubmitChecks, CapsAndMessages) {
  ServiceLimits limits;
  limits.max_scan_bytes = 100;
  limits.max_landmarks = 1;
  SubmitSpec s;
  s.template_name = "mannequin";
  s.landmarks_json = R"({"points": {"a": [0,0,0]}})";
  s.scan_digest = sha256_of("x");
  s.scan_size = 50;
  const std::vector<std::string> templates = {"mannequin"};
  EXPECT_TRUE(check_submit(s, limits, templates).ok()) << "a valid header";
  s.scan_size = 101;
  EXPECT_EQ(check_submit(s, limits, templates).code(), absl::StatusCode::kResourceExhausted)
      << "scan over the cap";
  s.scan_size = 50;
  s.landmarks_json = R"({"points": {"a": [0,0,0], "b": [1,1,1]}})";
  EXPECT_EQ(check_submit(s, limits, templates).code(), absl::StatusCode::kResourceExhausted)
      << "too many landmarks";
  s.landmarks_json = "not json";
  EXPECT_EQ(check_submit(s, limits, templates).code(), absl::StatusCode::kInvalidArgument)
      << "landmarks must be JSON";
  s.landmarks_json = R"({"points": {"a": [0,0,0]}})";
  s.template_name = "nope";
  EXPECT_EQ(check_submit(s, limits, templates).code(), absl::StatusCode::kInvalidArgument)
      << "unknown template";
}

TEST(CheckSubmit, InvalidLandmarkJsonSaysWhere) {
  SubmitSpec s;
  s.template_name = "mannequin";
  s.scan_size = 10;
  s.scan_digest = sha256_of("x");
  s.landmarks_json = R"({"units": "m", "points": {"left_knee": [NaN, 0, 0]}})";
  const Status bad = check_submit(s, ServiceLimits{}, {"mannequin"});
  EXPECT_EQ(bad.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.message().find("not valid JSON (at byte "), std::string_view::npos)
      << bad.message();
  // Found by fuzz_submit_header: an overflowing number made the parser throw out_of_range,
  // which check_submit let escape and the front end's thread terminated on.
  s.landmarks_json = R"({"points": {"left_knee": [0.3E999999999999997, 0, 0]}})";
  const Status overflow = check_submit(s, ServiceLimits{}, {"mannequin"});
  EXPECT_EQ(overflow.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(overflow.message().find("does not fit in a double"), std::string_view::npos)
      << overflow.message();
  s.landmarks_json = "[1, 2]";
  EXPECT_NE(check_submit(s, ServiceLimits{}, {"mannequin"}).message().find("not array"),
            std::string_view::npos);
}

TEST(StreamSlotsTest, PerTenantCap) {
  StreamSlots slots("uploads", 2);
  auto a = slots.acquire(TenantId("t"));
  auto b = slots.acquire(TenantId("t"));
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(slots.acquire(TenantId("t")).status().code(), absl::StatusCode::kResourceExhausted)
      << "third concurrent upload of a tenant";
  EXPECT_TRUE(slots.acquire(TenantId("u")).ok()) << "other tenants are unaffected";
  { auto moved = std::move(*a); }
  EXPECT_TRUE(slots.acquire(TenantId("t")).ok()) << "a released slot is reusable";
}

}  // namespace
}  // namespace scanrig::service
