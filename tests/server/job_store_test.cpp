// The JobStore contract on both stores (SQLite, PostgreSQL): round trips, idempotency keys,
// claims, rollbacks, transitions log, leases, paging; SQLite's lock file; PostgreSQL's
// concurrent front ends (claims, keys and migrations from several connections at once).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <thread>

#include "server/clock.h"
#include "server/job_queue.h"
#include "server/pg_job_store.h"
#include "server/pg_listener.h"
#include "server/sqlite_job_store.h"
#include "stores_under_test.h"

namespace scanrig::service {
namespace {

namespace fs = std::filesystem;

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

class JobStoreContract : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("scanrig-store-" + random_hex(6));
    fs::create_directories(dir_);
    std::string skip;
    owned_ = open_fresh_store(GetParam(), dir_, &skip, &conninfo_);
    if (!owned_) GTEST_SKIP() << skip;
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path dir_;
  std::string conninfo_;  ///< PostgreSQL only
  std::unique_ptr<JobStore> owned_;
  JobStore& store() { return *owned_; }
};

INSTANTIATE_TEST_SUITE_P(Stores, JobStoreContract, StoreKinds(), StoreKindName);

class JobStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("scanrig-store-" + random_hex(6));
    fs::create_directories(dir_);
    ASSERT_TRUE(store_.open((dir_ / "jobs.db").string()).ok()) << "opening a fresh store";
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path dir_;
  SqliteJobStore store_;
};

TEST_P(JobStoreContract, InsertFindAndRoundTripEveryField) {
  JobRecord j = make_job("acme", "k1");
  j.settings_json = R"({"fit":{}})";
  j.landmarks_json = R"({"points":{}})";
  j.artifacts = {{"report.json", 12, BlobDigest(std::string(64, 'b'))}};
  j.levels = {{0, "L0", {{"rms_error_mm", 1.5}}}};
  auto made = store().insert_job(j);
  ASSERT_TRUE(made.ok()) << made.status();
  EXPECT_TRUE(made->created) << "a new key creates a job";
  EXPECT_GT(made->job.seq, 0) << "the store assigns seq";
  auto found = store().find_job(j.id);
  ASSERT_TRUE(found.ok() && found->has_value()) << "the inserted job is found by id";
  EXPECT_EQ((*found)->settings_json, j.settings_json) << "settings survive the round trip";
  ASSERT_EQ((*found)->artifacts.size(), 1u) << "artifacts survive the round trip";
  EXPECT_EQ((*found)->artifacts[0].digest, j.artifacts[0].digest) << "artifact digest";
  ASSERT_EQ((*found)->levels.size(), 1u) << "levels survive the round trip";
  EXPECT_DOUBLE_EQ((*found)->levels[0].metrics.at("rms_error_mm"), 1.5) << "level metric";
  EXPECT_EQ((*found)->levels[0].name, "L0") << "level name";
}

TEST_P(JobStoreContract, SameKeyReturnsTheFirstJobPerTenant) {
  const JobRecord a = make_job("acme", "k1");
  ASSERT_TRUE(store().insert_job(a).ok());
  auto again = store().insert_job(make_job("acme", "k1"));
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_FALSE(again->created) << "the same key must not create a second job";
  EXPECT_EQ(again->job.id, a.id) << "the same key returns the first job";
  auto other = store().insert_job(make_job("globex", "k1"));
  ASSERT_TRUE(other.ok());
  EXPECT_TRUE(other->created) << "keys are per tenant";
  auto list = store().list_jobs({});
  ASSERT_TRUE(list.ok());
  EXPECT_EQ(list->size(), 2u) << "exactly two jobs exist";
}

TEST_P(JobStoreContract, ClaimTakesOldestEligibleAndLogsTransitions) {
  JobRecord later = make_job("acme");
  ASSERT_TRUE(store().insert_job(make_job("acme")).ok());
  auto first = store().list_jobs({});
  ASSERT_TRUE(first.ok() && first->size() == 1u);
  const JobId oldest = (*first)[0].id;
  later.not_before_ms = 5000;
  ASSERT_TRUE(store().insert_job(later).ok());

  auto claim = [&](int64_t now) {
    return store().claim_next(now, [](JobRecord& j) {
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
  auto log = store().transitions(oldest);
  ASSERT_TRUE(log.ok());
  ASSERT_EQ(log->size(), 2u) << "insert and claim are logged";
  EXPECT_EQ((*log)[1].to, JobState::kRunning) << "the claim is logged as RUNNING";
}

TEST_P(JobStoreContract, JobCountsByStateAndEligibleNow) {
  auto empty = store().job_counts(0);
  ASSERT_TRUE(empty.ok()) << empty.status();
  EXPECT_TRUE(empty->by_state.empty()) << "an empty store has no state with jobs";
  EXPECT_EQ(empty->eligible, 0) << "an empty store has nothing eligible";
  ASSERT_TRUE(store().insert_job(make_job("acme")).ok());
  JobRecord later = make_job("acme");
  later.not_before_ms = 5000;
  ASSERT_TRUE(store().insert_job(later).ok());
  JobRecord done = make_job("globex");
  done.state = JobState::kSucceeded;
  ASSERT_TRUE(store().insert_job(done).ok());
  auto c = store().job_counts(2000);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->by_state[JobState::kQueued], 2) << "both queued jobs are counted";
  EXPECT_EQ(c->by_state[JobState::kSucceeded], 1) << "the finished job is counted";
  EXPECT_EQ(c->by_state.count(JobState::kRunning), 0u) << "no job runs";
  EXPECT_EQ(c->eligible, 1) << "the backed-off job is not eligible at t=2000";
  auto after = store().job_counts(6000);
  ASSERT_TRUE(after.ok());
  EXPECT_EQ(after->eligible, 2) << "both are eligible after the backoff";
}

TEST_P(JobStoreContract, FailedMutationRollsBack) {
  const JobRecord j = make_job("acme");
  ASSERT_TRUE(store().insert_job(j).ok());
  auto r = store().update_job(j.id, [](JobRecord& x) {
    x.state = JobState::kSucceeded;
    return absl::FailedPreconditionError("lease lost");
  });
  EXPECT_EQ(r.status().code(), absl::StatusCode::kFailedPrecondition) << "status passes through";
  auto found = store().find_job(j.id);
  ASSERT_TRUE(found.ok() && found->has_value());
  EXPECT_EQ((*found)->state, JobState::kQueued) << "a rejected mutation changes nothing";
  EXPECT_EQ(store()
                .update_job(JobId("j-missing"), [](JobRecord&) { return absl::OkStatus(); })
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

TEST_P(JobStoreContract, ExpiredLeasesAndPaging) {
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(store().insert_job(make_job("acme")).ok());
  auto c = store().claim_next(0, [](JobRecord& j) {
    j.state = JobState::kRunning;
    j.lease_expires_ms = 100;
    return absl::OkStatus();
  });
  ASSERT_TRUE(c.ok() && c->has_value());
  auto requeue = [](JobRecord& j) {
    j.state = JobState::kQueued;
    j.lease_expires_ms = 0;
    return absl::OkStatus();
  };
  auto none = store().rescue_expired(50, 10, requeue);
  ASSERT_TRUE(none.ok()) << none.status();
  EXPECT_TRUE(none->empty()) << "a lease is not expired before its time";
  auto one = store().rescue_expired(150, 10, requeue);
  ASSERT_TRUE(one.ok()) << one.status();
  ASSERT_EQ(one->size(), 1u) << "the lease expired at 100";
  EXPECT_EQ(one->front().state, JobState::kQueued) << "returned as written";
  auto again = store().rescue_expired(150, 10, requeue);
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(again->empty()) << "a rescued lease is not rescued again";
  auto log = store().transitions(one->front().id);
  ASSERT_TRUE(log.ok());
  ASSERT_EQ(log->size(), 3u) << "inserted, claimed, rescued";
  EXPECT_EQ(log->back().from, JobState::kRunning);
  EXPECT_EQ(log->back().to, JobState::kQueued);
  ListQuery q;
  q.tenant = TenantId("acme");
  q.limit = 3;
  auto page1 = store().list_jobs(q);
  ASSERT_TRUE(page1.ok() && page1->size() == 3u) << "page of 3";
  q.before_seq = page1->back().seq;
  auto page2 = store().list_jobs(q);
  ASSERT_TRUE(page2.ok());
  EXPECT_EQ(page2->size(), 2u) << "the second page holds the remaining 2";
  EXPECT_LT(page2->front().seq, page1->back().seq) << "pages are newest first, disjoint";
  ListQuery by_state;
  by_state.state = JobState::kQueued;
  auto queued = store().list_jobs(by_state);
  ASSERT_TRUE(queued.ok());
  EXPECT_EQ(queued->size(), 5u) << "state filter (the rescued job is queued again)";
}

// Several front ends on one PostgreSQL database: each store below is one front end's
// connection.
class PgFrontEnds : public ::testing::Test {
 protected:
  void SetUp() override {
    auto& pg = testing::ThrowawayPostgres::shared();
    if (!pg.ok()) GTEST_SKIP() << pg.why();
    conninfo_ = pg.conninfo(pg.create_database());
  }
  std::unique_ptr<PgJobStore> connect() {
    auto s = std::make_unique<PgJobStore>();
    const Status opened = s->open(conninfo_);
    EXPECT_TRUE(opened.ok()) << opened;
    return s;
  }
  std::string conninfo_;
};

TEST_F(PgFrontEnds, MigrationsFromFourStartingAtOnceApplyOnce) {
  std::vector<std::unique_ptr<PgJobStore>> stores(4);
  std::vector<std::thread> starts;
  for (auto& s : stores) starts.emplace_back([&] { s = connect(); });
  for (auto& t : starts) t.join();
  for (auto& s : stores) {
    auto v = s->schema_version();
    ASSERT_TRUE(v.ok()) << v.status();
    EXPECT_EQ(*v, 2) << "jobs (1) and blobs (2)";
  }
  ASSERT_TRUE(stores[0]->insert_job(make_job("acme")).ok());
  EXPECT_EQ(stores[3]->list_jobs({})->size(), 1u) << "one schema, shared";
}

TEST_F(PgFrontEnds, ConcurrentClaimsTakeEachJobOnce) {
  auto seed = connect();
  constexpr int kJobs = 60;
  for (int i = 0; i < kJobs; ++i) ASSERT_TRUE(seed->insert_job(make_job("acme")).ok());
  std::vector<std::unique_ptr<PgJobStore>> fronts;
  for (int i = 0; i < 3; ++i) fronts.push_back(connect());
  std::mutex mutex;
  std::multiset<std::string> claimed;
  std::vector<std::thread> workers;
  for (auto& f : fronts) {
    workers.emplace_back([&, store = f.get()] {
      while (true) {
        auto c = store->claim_next(0, [](JobRecord& j) {
          j.state = JobState::kRunning;
          j.attempt += 1;
          return absl::OkStatus();
        });
        ASSERT_TRUE(c.ok()) << c.status();
        if (!c->has_value()) return;
        std::lock_guard lock(mutex);
        claimed.insert((*c)->id.value());
      }
    });
  }
  for (auto& t : workers) t.join();
  EXPECT_EQ(claimed.size(), static_cast<size_t>(kJobs)) << "every job was claimed";
  EXPECT_EQ(std::set<std::string>(claimed.begin(), claimed.end()).size(), claimed.size())
      << "no job was claimed twice";
  for (const std::string& id : std::set<std::string>(claimed.begin(), claimed.end())) {
    auto log = seed->transitions(JobId(id));
    ASSERT_TRUE(log.ok());
    EXPECT_EQ(log->size(), 2u) << id << ": inserted, claimed once";
  }
}

TEST_F(PgFrontEnds, OneKeyFromSeveralFrontEndsAtOnceMakesOneJob) {
  std::vector<std::unique_ptr<PgJobStore>> fronts;
  for (int i = 0; i < 4; ++i) fronts.push_back(connect());
  for (int round = 0; round < 10; ++round) {
    const std::string key = "booth-retry-" + std::to_string(round);
    std::atomic<int> created{0};
    std::vector<std::thread> submits;
    for (auto& f : fronts) {
      submits.emplace_back([&, store = f.get()] {
        auto made = store->insert_job(make_job("acme", key));
        ASSERT_TRUE(made.ok()) << made.status();
        created += made->created ? 1 : 0;
      });
    }
    for (auto& t : submits) t.join();
    EXPECT_EQ(created.load(), 1) << key << ": exactly one front end made the job";
  }
  EXPECT_EQ(fronts[0]->list_jobs({})->size(), 10u);
}

TEST_F(PgFrontEnds, AServerRestartIsUnavailableThenServes) {
  auto store = connect();
  ASSERT_TRUE(store->insert_job(make_job("acme")).ok());
  auto& pg = testing::ThrowawayPostgres::shared();
  ASSERT_TRUE(pg.stop("immediate"));
  auto down = store->list_jobs({});
  EXPECT_EQ(down.status().code(), absl::StatusCode::kUnavailable) << down.status();
  ASSERT_TRUE(pg.start());
  auto up = store->list_jobs({});
  ASSERT_TRUE(up.ok()) << "reconnects on the next call: " << up.status();
  EXPECT_EQ(up->size(), 1u) << "the committed job survived the crash";
}

// Two front ends (a store and a queue each, on one database) sweeping for expired leases with
// a lease of 20 ms, while a worker on each leases jobs and never heartbeats: every attempt's
// lease expires, and both front ends race to rescue it.
TEST_F(PgFrontEnds, TwoFrontEndsRescuingTheSameExpiredLeasesEndEachAttemptOnce) {
  constexpr int kJobs = 120;
  constexpr int kAttempts = 3;
  constexpr int kLeases = kJobs * kAttempts;
  QueueSettings settings;
  settings.lease_ttl_ms = 20;
  settings.heartbeat_interval_ms = 5;
  settings.max_attempts = kAttempts;
  settings.retry_base_ms = 0;  // a rescued job is eligible again at once
  settings.retry_cap_ms = 0;
  ASSERT_TRUE(settings.validate().ok());
  SystemClock clock;
  std::vector<std::unique_ptr<PgJobStore>> stores;
  std::vector<std::unique_ptr<JobQueue>> queues;
  for (int i = 0; i < 2; ++i) {
    stores.push_back(connect());
    queues.push_back(std::make_unique<JobQueue>(*stores.back(), clock, settings));
  }
  const Principal client{TenantId("acme"), Role::kClient};
  for (int i = 0; i < kJobs; ++i) {
    SubmitSpec spec;
    spec.template_name = "mannequin";
    spec.scan_digest = BlobDigest(std::string(64, 'a'));
    spec.scan_size = 10;
    ASSERT_TRUE(queues[static_cast<size_t>(i % 2)]->submit(client, spec).ok());
  }
  std::atomic<int> leased{0}, rescued{0};
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  auto running = [&] {
    return rescued.load() < kLeases && std::chrono::steady_clock::now() < deadline;
  };
  std::vector<std::thread> threads;
  for (auto& queue : queues) {
    threads.emplace_back([&, q = queue.get()] {
      while (running()) {
        auto n = q->sweep_expired();
        ASSERT_TRUE(n.ok()) << n.status();
        rescued += *n;
      }
    });
    threads.emplace_back([&, q = queue.get()] {
      while (running()) {
        auto l = q->lease(WorkerId("silent"), 0);
        ASSERT_TRUE(l.ok()) << l.status();
        if (l->has_value()) {
          ++leased;
        } else {
          std::this_thread::sleep_for(std::chrono::milliseconds(1));
        }
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(leased.load(), kLeases) << "each attempt of each job leased once";
  EXPECT_EQ(rescued.load(), kLeases) << "each expired attempt rescued once, by one front end";
  ListQuery all;
  all.limit = kJobs + 1;
  auto jobs = stores[0]->list_jobs(all);
  ASSERT_TRUE(jobs.ok());
  ASSERT_EQ(jobs->size(), static_cast<size_t>(kJobs));
  for (const JobRecord& job : *jobs) {
    EXPECT_EQ(job.state, JobState::kFailed) << job.id.value() << ": out of attempts";
    EXPECT_EQ(job.attempt, kAttempts) << job.id.value() << ": attempts counted once";
    auto log = stores[1]->transitions(job.id);
    ASSERT_TRUE(log.ok());
    std::map<int, int> leases, ends;
    for (const TransitionRecord& t : *log) {
      if (t.to == JobState::kRunning) ++leases[t.attempt];
      if (t.from == JobState::kRunning) ++ends[t.attempt];
    }
    for (int attempt = 1; attempt <= kAttempts; ++attempt) {
      EXPECT_EQ(leases[attempt], 1) << job.id.value() << " attempt " << attempt << " leased";
      EXPECT_EQ(ends[attempt], 1) << job.id.value() << " attempt " << attempt << " rescued";
    }
    EXPECT_EQ(log->size(), static_cast<size_t>(1 + 2 * kAttempts)) << job.id.value();
  }
}

// A worker long-polling Lease on front end B while front end A accepts a job: A's commit
// NOTIFYs, B's listener wakes B's queue, and the lease comes at once instead of at B's next poll
// of the store (20 s here, longer than the lease's wait: without the notification it would
// return empty). Again after the server restarts (the listener reconnects).
TEST_F(PgFrontEnds, ALeaseWaitingOnOneFrontEndWakesWhenAnotherQueuesAJob) {
  QueueSettings settings;
  settings.poll_interval_ms = 20'000;
  SystemClock clock;
  auto store_a = connect();
  auto store_b = connect();
  JobQueue a(*store_a, clock, settings);
  JobQueue b(*store_b, clock, settings);
  PgListener listener;
  ASSERT_TRUE(
      listener.start(conninfo_, [&](int jobs) { b.changed_elsewhere(jobs); }, {50, ""}).ok());
  const Principal client{TenantId("acme"), Role::kClient};
  SubmitSpec spec;
  spec.template_name = "mannequin";
  spec.scan_digest = BlobDigest(std::string(64, 'a'));
  spec.scan_size = 10;
  using Steady = std::chrono::steady_clock;
  auto submit_on_a_lease_on_b = [&](const std::string& when) {
    std::optional<Lease> got;
    Steady::time_point leased_at;
    std::thread worker([&] {
      auto l = b.lease(WorkerId("w"), 10'000);
      leased_at = Steady::now();
      ASSERT_TRUE(l.ok()) << l.status();
      got = *l;
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // B's lease is waiting
    const auto submitted_at = Steady::now();
    ASSERT_TRUE(a.submit(client, spec).ok());
    worker.join();
    ASSERT_TRUE(got.has_value()) << when << ": B's waiting lease got A's job";
    const auto ms =
        std::chrono::duration_cast<std::chrono::milliseconds>(leased_at - submitted_at).count();
    std::printf("%s: submit on A -> lease on B in %lld ms (poll interval %lld ms)\n", when.c_str(),
                static_cast<long long>(ms), static_cast<long long>(settings.poll_interval_ms));
    EXPECT_LT(ms, settings.poll_interval_ms / 10) << when;
  };
  for (int round = 0; round < 3; ++round) submit_on_a_lease_on_b("round " + std::to_string(round));
  auto& pg = testing::ThrowawayPostgres::shared();
  ASSERT_TRUE(pg.stop("immediate"));
  ASSERT_TRUE(pg.start());
  const auto deadline = Steady::now() + std::chrono::seconds(20);
  while (listener.reconnects() == 0 && Steady::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_EQ(listener.reconnects(), 1) << "the listener reconnected after the restart";
  for (PgJobStore* store : {store_a.get(), store_b.get()}) {
    // The first call after the restart finds the connection lost; the next reconnects.
    for (int i = 0; i < 3 && !store->ping().ok(); ++i) {
    }
    ASSERT_TRUE(store->ping().ok());
  }
  submit_on_a_lease_on_b("after a restart");
}

}  // namespace
}  // namespace scanrig::service
