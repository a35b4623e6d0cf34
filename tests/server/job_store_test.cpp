// SqliteJobStore: durability settings, idempotency keys, claims, transitions log, lock file.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "server/sqlite_job_store.h"

namespace scanrig::service {
namespace {

namespace fs = std::filesystem;

class JobStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("scanrig-store-" + random_hex(6));
    fs::create_directories(dir_);
    ASSERT_TRUE(store_.open((dir_ / "jobs.db").string()).ok()) << "opening a fresh store";
  }
  void TearDown() override { fs::remove_all(dir_); }

  JobRecord make_job(const std::string& tenant, const std::string& key = "") {
    JobRecord j;
    j.id = JobId::generate();
    j.tenant = TenantId(tenant);
    j.idempotency_key = key;
    j.request_digest = "digest-" + key;
    j.template_name = "mannequin";
    j.scan_digest = BlobDigest(std::string(64, 'a'));
    j.scan_size = 10;
    j.created_ms = j.updated_ms = 1000;
    return j;
  }

  fs::path dir_;
  SqliteJobStore store_;
};

TEST_F(JobStoreTest, InsertFindAndRoundTripEveryField) {
  JobRecord j = make_job("acme", "k1");
  j.settings_json = R"({"fit":{}})";
  j.landmarks_json = R"({"points":{}})";
  j.artifacts = {{"report.json", 12, BlobDigest(std::string(64, 'b'))}};
  j.levels = {{0, "L0", {{"rms_error_mm", 1.5}}}};
  auto made = store_.insert_job(j);
  ASSERT_TRUE(made.ok()) << made.status();
  EXPECT_TRUE(made->created) << "a new key creates a job";
  EXPECT_GT(made->job.seq, 0) << "the store assigns seq";
  auto found = store_.find_job(j.id);
  ASSERT_TRUE(found.ok() && found->has_value()) << "the inserted job is found by id";
  EXPECT_EQ((*found)->settings_json, j.settings_json) << "settings survive the round trip";
  ASSERT_EQ((*found)->artifacts.size(), 1u) << "artifacts survive the round trip";
  EXPECT_EQ((*found)->artifacts[0].digest, j.artifacts[0].digest) << "artifact digest";
  ASSERT_EQ((*found)->levels.size(), 1u) << "levels survive the round trip";
  EXPECT_DOUBLE_EQ((*found)->levels[0].metrics.at("rms_error_mm"), 1.5) << "level metric";
  EXPECT_EQ((*found)->levels[0].name, "L0") << "level name";
}

TEST_F(JobStoreTest, SameKeyReturnsTheFirstJobPerTenant) {
  const JobRecord a = make_job("acme", "k1");
  ASSERT_TRUE(store_.insert_job(a).ok());
  auto again = store_.insert_job(make_job("acme", "k1"));
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_FALSE(again->created) << "the same key must not create a second job";
  EXPECT_EQ(again->job.id, a.id) << "the same key returns the first job";
  auto other = store_.insert_job(make_job("globex", "k1"));
  ASSERT_TRUE(other.ok());
  EXPECT_TRUE(other->created) << "keys are per tenant";
  auto list = store_.list_jobs({});
  ASSERT_TRUE(list.ok());
  EXPECT_EQ(list->size(), 2u) << "exactly two jobs exist";
}

TEST_F(JobStoreTest, ClaimTakesOldestEligibleAndLogsTransitions) {
  JobRecord later = make_job("acme");
  ASSERT_TRUE(store_.insert_job(make_job("acme")).ok());
  auto first = store_.list_jobs({});
  ASSERT_TRUE(first.ok() && first->size() == 1u);
  const JobId oldest = (*first)[0].id;
  later.not_before_ms = 5000;
  ASSERT_TRUE(store_.insert_job(later).ok());

  auto claim = [&](int64_t now) {
    return store_.claim_next(now, [](JobRecord& j) {
      j.state = JobState::kRunning;
      j.attempt += 1;
      return absl::OkStatus();
    });
  };
  auto c1 = claim(2000);
  ASSERT_TRUE(c1.ok() && c1->has_value()) << "one job is eligible at t=2000";
  EXPECT_EQ((*c1)->id, oldest) << "the oldest job is claimed first";
  auto c2 = claim(2000);
  ASSERT_TRUE(c2.ok());
  EXPECT_FALSE(c2->has_value()) << "the backed-off job is not eligible before not_before_ms";
  auto c3 = claim(6000);
  ASSERT_TRUE(c3.ok() && c3->has_value()) << "the backed-off job is eligible after its time";
  auto log = store_.transitions(oldest);
  ASSERT_TRUE(log.ok());
  ASSERT_EQ(log->size(), 2u) << "insert and claim are logged";
  EXPECT_EQ((*log)[1].to, JobState::kRunning) << "the claim is logged as RUNNING";
}

TEST_F(JobStoreTest, FailedMutationRollsBack) {
  const JobRecord j = make_job("acme");
  ASSERT_TRUE(store_.insert_job(j).ok());
  auto r = store_.update_job(j.id, [](JobRecord& x) {
    x.state = JobState::kSucceeded;
    return absl::FailedPreconditionError("lease lost");
  });
  EXPECT_EQ(r.status().code(), absl::StatusCode::kFailedPrecondition) << "status passes through";
  auto found = store_.find_job(j.id);
  ASSERT_TRUE(found.ok() && found->has_value());
  EXPECT_EQ((*found)->state, JobState::kQueued) << "a rejected mutation changes nothing";
  EXPECT_EQ(store_.update_job(JobId("j-missing"), [](JobRecord&) { return absl::OkStatus(); })
                .status()
                .code(),
            absl::StatusCode::kNotFound)
      << "updating a missing job is NOT_FOUND";
}

TEST_F(JobStoreTest, SecondWriterIsRefusedAndDataSurvivesReopen) {
  const JobRecord j = make_job("acme", "k");
  ASSERT_TRUE(store_.insert_job(j).ok());
  SqliteJobStore second;
  const Status s = second.open((dir_ / "jobs.db").string());
  EXPECT_EQ(s.code(), absl::StatusCode::kFailedPrecondition)
      << "a second writer on the same file must be refused: " << s;
  SqliteJobStore reader;
  ASSERT_TRUE(reader.open((dir_ / "jobs.db").string(), /*read_only=*/true).ok());
  auto found = reader.find_job(j.id);
  ASSERT_TRUE(found.ok() && found->has_value()) << "a committed job is visible to a reader";
  EXPECT_TRUE(store_.check_integrity().ok()) << "integrity_check is ok";
}

TEST_F(JobStoreTest, ExpiredLeasesAndPaging) {
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(store_.insert_job(make_job("acme")).ok());
  auto c = store_.claim_next(0, [](JobRecord& j) {
    j.state = JobState::kRunning;
    j.lease_expires_ms = 100;
    return absl::OkStatus();
  });
  ASSERT_TRUE(c.ok() && c->has_value());
  auto none = store_.expired_leases(50, 10);
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->empty()) << "a lease is not expired before its time";
  auto one = store_.expired_leases(150, 10);
  ASSERT_TRUE(one.ok());
  EXPECT_EQ(one->size(), 1u) << "the lease expired at 100";
  ListQuery q;
  q.tenant = TenantId("acme");
  q.limit = 3;
  auto page1 = store_.list_jobs(q);
  ASSERT_TRUE(page1.ok() && page1->size() == 3u) << "page of 3";
  q.before_seq = page1->back().seq;
  auto page2 = store_.list_jobs(q);
  ASSERT_TRUE(page2.ok());
  EXPECT_EQ(page2->size(), 2u) << "the second page holds the remaining 2";
  EXPECT_LT(page2->front().seq, page1->back().seq) << "pages are newest first, disjoint";
  ListQuery by_state;
  by_state.state = JobState::kQueued;
  auto queued = store_.list_jobs(by_state);
  ASSERT_TRUE(queued.ok());
  EXPECT_EQ(queued->size(), 4u) << "state filter";
}

}  // namespace
}  // namespace scanrig::service
