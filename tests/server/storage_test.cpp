// Storage: the blob collector, quotas and the retention sweep over a real SqliteJobStore and
// FileBlobStore in a temporary folder (server/retention.h, server/storage_budget.h).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/stat.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <random>
#include <string>
#include <thread>

#include "proto/contract/sha256.h"
#include "server/blob_store.h"
#include "server/retention.h"
#include "server/sqlite_job_store.h"
#include "server/storage_budget.h"

namespace scanrig::service {
namespace {

namespace fs = std::filesystem;

int64_t unix_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// Dates a blob's file `age_ms` in the past, as if it had been written then; false if the
// blob is gone.
bool date_back(const FileBlobStore& blobs, const BlobDigest& d, int64_t age_ms) {
  const int64_t t = unix_ms() - age_ms;
  const timespec when{static_cast<time_t>(t / 1000), static_cast<long>((t % 1000) * 1'000'000)};
  const timespec times[2] = {when, when};
  return utimensat(AT_FDCWD, blobs.path_of(d).c_str(), times, 0) == 0;
}

void age_blob(const FileBlobStore& blobs, const BlobDigest& d, int64_t age_ms) {
  ASSERT_TRUE(date_back(blobs, d, age_ms)) << blobs.path_of(d);
}

class StorageTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("scanrig-storage-" + random_hex(6));
    fs::create_directories(dir_);
    ASSERT_TRUE(store_.open((dir_ / "jobs.db").string()).ok());
    blobs_ = std::make_unique<FileBlobStore>((dir_ / "blobs").string());
    ASSERT_TRUE(blobs_->init().ok());
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A job of `tenant` whose scan is `scan` (stored), finished `finished_ago_ms` ago (0: queued).
  JobRecord add_job(const std::string& tenant, const std::string& scan, int64_t finished_ago_ms) {
    auto stored = blobs_->put(scan);
    EXPECT_TRUE(stored.ok()) << stored.status();
    return record_job(tenant, *stored, finished_ago_ms);
  }

  // The job naming an already stored blob, as the front end makes it after the commit.
  JobRecord record_job(const std::string& tenant, const BlobWriteResult& stored,
                       int64_t finished_ago_ms) {
    JobRecord j;
    j.id = JobId::generate();
    j.tenant = TenantId(tenant);
    j.request_digest = "d";
    j.template_name = "mannequin";
    j.scan_digest = stored.digest;
    j.scan_size = stored.size;
    j.created_ms = j.updated_ms = unix_ms() - finished_ago_ms - 1000;
    if (finished_ago_ms > 0) {
      j.state = JobState::kSucceeded;
      j.finished_ms = unix_ms() - finished_ago_ms;
    }
    auto made = store_.insert_job(j);
    EXPECT_TRUE(made.ok()) << made.status();
    return made->job;
  }

  fs::path dir_;
  SqliteJobStore store_;
  std::unique_ptr<FileBlobStore> blobs_;
};

TEST_F(StorageTest, CollectorDeletesOnlyOldUnreferencedBlobs) {
  const JobRecord kept = add_job("acme", "scan of a live job", 0);
  age_blob(*blobs_, kept.scan_digest, 3'600'000);
  auto old_orphan = blobs_->put("an upload whose job was never made");
  auto new_orphan = blobs_->put("an upload whose job is being made right now");
  ASSERT_TRUE(old_orphan.ok() && new_orphan.ok());
  age_blob(*blobs_, old_orphan->digest, 3'600'000);
  RetentionSettings r;
  r.blob_grace_ms = 60'000;
  auto swept = sweep_storage(store_, *blobs_, r, unix_ms());
  ASSERT_TRUE(swept.ok()) << swept.status();
  EXPECT_EQ(swept->blobs.examined, 3);
  EXPECT_EQ(swept->blobs.deleted, 1) << "only the old orphan goes";
  EXPECT_EQ(swept->blobs.spared_recent, 1);
  EXPECT_EQ(swept->blobs.bytes_freed, 34);
  EXPECT_TRUE(blobs_->contains(kept.scan_digest)) << "a job's scan is kept however old";
  EXPECT_FALSE(blobs_->contains(old_orphan->digest));
  EXPECT_TRUE(blobs_->contains(new_orphan->digest)) << "within the grace";
}

TEST_F(StorageTest, RecommittingAStoredBlobRedatesIt) {
  auto first = blobs_->put("the same bytes twice");
  ASSERT_TRUE(first.ok());
  age_blob(*blobs_, first->digest, 3'600'000);
  auto second = blobs_->put("the same bytes twice");
  ASSERT_TRUE(second.ok());
  EXPECT_TRUE(second->already_stored);
  RetentionSettings r;
  r.blob_grace_ms = 60'000;
  auto swept = sweep_storage(store_, *blobs_, r, unix_ms());
  ASSERT_TRUE(swept.ok());
  EXPECT_EQ(swept->blobs.deleted, 0)
      << "a blob just committed again is about to be named by a job: spared";
  EXPECT_TRUE(blobs_->contains(first->digest));
}

TEST_F(StorageTest, StoredBytesFollowCommitsAndCollectionsAndAreRecountedAtInit) {
  EXPECT_EQ(blobs_->stored_bytes(), 0);
  auto a = blobs_->put(std::string(1000, 'a'));
  auto b = blobs_->put(std::string(250, 'b'));
  ASSERT_TRUE(blobs_->put(std::string(1000, 'a')).ok());
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(blobs_->stored_bytes(), 1250) << "a deduplicated commit adds nothing";
  age_blob(*blobs_, b->digest, 3'600'000);
  RetentionSettings r;
  ASSERT_TRUE(sweep_storage(store_, *blobs_, r, unix_ms()).ok());
  EXPECT_EQ(blobs_->stored_bytes(), 1000);
  FileBlobStore reopened((dir_ / "blobs").string());
  ASSERT_TRUE(reopened.init().ok());
  EXPECT_EQ(reopened.stored_bytes(), 1000);
}

TEST_F(StorageTest, QuotasRefuseWhatWouldPassThemAndHoldsEndWithTheUpload) {
  add_job("acme", std::string(600, 's'), 0);
  StorageBudget budget(*blobs_, store_, /*max_total_bytes=*/2000, /*max_tenant_bytes=*/1000);
  {
    auto hold = budget.reserve(TenantId("acme"), 400);
    ASSERT_TRUE(hold.ok()) << hold.status();
    EXPECT_EQ(budget.held_bytes(), 400);
    auto over = budget.reserve(TenantId("acme"), 1);
    ASSERT_FALSE(over.ok());
    EXPECT_TRUE(absl::IsResourceExhausted(over.status()));
    EXPECT_NE(over.status().message().find("max_stored_bytes_per_tenant"), std::string::npos)
        << over.status();
    EXPECT_NE(over.status().message().find("1000 of 1000 bytes used"), std::string::npos)
        << over.status();
    auto other = budget.reserve(TenantId("globex"), 1000);
    ASSERT_TRUE(other.ok()) << "another tenant has its own quota";
    auto total = budget.reserve(TenantId("initech"), 1);
    ASSERT_FALSE(total.ok()) << "600 stored + 1400 held fill the 2000-byte total";
    EXPECT_NE(total.status().message().find("limits.max_stored_bytes)"), std::string::npos)
        << total.status();
  }
  EXPECT_EQ(budget.held_bytes(), 0) << "holds end with their uploads";
  EXPECT_TRUE(budget.reserve(TenantId("acme"), 400).ok());
}

TEST_F(StorageTest, RetentionDeletesFilesThenRecordsByEachTenantsPolicy) {
  const JobRecord fresh = add_job("acme", "acme fresh", 1000);
  const JobRecord old = add_job("acme", "acme old", 10 * kDayMs);
  const JobRecord ancient = add_job("acme", "acme ancient", 100 * kDayMs);
  const JobRecord booth_old = add_job("booth-7", "booth old", 3 * kDayMs);
  const JobRecord running = add_job("acme", "acme running", 0);
  for (const JobRecord* j : {&fresh, &old, &ancient, &booth_old, &running}) {
    age_blob(*blobs_, j->scan_digest, 200 * kDayMs);
  }
  RetentionSettings r;
  r.defaults = {.files_ms = 7 * kDayMs, .records_ms = 90 * kDayMs};
  r.tenants["booth-7"] = {.files_ms = 2 * kDayMs};
  ASSERT_TRUE(r.validate().ok());
  auto swept = sweep_storage(store_, *blobs_, r, unix_ms());
  ASSERT_TRUE(swept.ok()) << swept.status();
  EXPECT_EQ(swept->jobs_files_deleted, 2) << "acme old and booth old";
  EXPECT_EQ(swept->records_deleted, 1) << "acme ancient";
  EXPECT_EQ(swept->blobs.deleted, 3);
  auto find = [&](const JobRecord& j) { return *store_.find_job(j.id); };
  EXPECT_EQ(find(fresh)->files_deleted_ms, 0);
  EXPECT_GT(find(old)->files_deleted_ms, 0);
  EXPECT_GT(find(booth_old)->files_deleted_ms, 0);
  EXPECT_FALSE(find(ancient).has_value());
  EXPECT_TRUE(store_.transitions(ancient.id)->empty()) << "its log goes with it";
  EXPECT_TRUE(blobs_->contains(fresh.scan_digest));
  EXPECT_TRUE(blobs_->contains(running.scan_digest)) << "an unfinished job is never expired";
  EXPECT_FALSE(blobs_->contains(old.scan_digest));
  EXPECT_FALSE(blobs_->contains(booth_old.scan_digest));
  EXPECT_EQ(*store_.tenant_bytes(TenantId("acme")), fresh.scan_size + running.scan_size)
      << "the quota is charged only what is kept";
  auto again = sweep_storage(store_, *blobs_, r, unix_ms());
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->jobs_files_deleted + again->records_deleted + again->blobs.deleted, 0)
      << "a second sweep finds nothing more";

  RetentionSettings bad;
  bad.defaults = {.files_ms = 10, .records_ms = 5};
  EXPECT_NE(bad.validate().message().find("files_ms (10) exceeds records_ms (5)"),
            std::string::npos)
      << bad.validate();
}

TEST_F(StorageTest, ASharedScanStaysWhileAnyJobKeepsIt) {
  const JobRecord expired = add_job("acme", "one scan, two jobs", 30 * kDayMs);
  const JobRecord live = add_job("acme", "one scan, two jobs", 0);
  ASSERT_EQ(expired.scan_digest, live.scan_digest);
  age_blob(*blobs_, live.scan_digest, 60 * kDayMs);
  RetentionSettings r;
  r.defaults.files_ms = kDayMs;
  auto swept = sweep_storage(store_, *blobs_, r, unix_ms());
  ASSERT_TRUE(swept.ok());
  EXPECT_EQ(swept->jobs_files_deleted, 1);
  EXPECT_TRUE(blobs_->contains(live.scan_digest));
}

// Uploads commit blobs and make jobs of them, a moment apart, while the collector sweeps
// without pause: no job ever names a blob that is gone.
TEST_F(StorageTest, CollectorRacingUploadsNeverTakesABlobAJobNeeds) {
  std::atomic<bool> done{false};
  std::atomic<int64_t> collected{0};
  std::thread collector([&] {
    RetentionSettings r;
    r.blob_grace_ms = 2000;
    while (!done.load()) {
      auto swept = sweep_storage(store_, *blobs_, r, unix_ms());
      ASSERT_TRUE(swept.ok()) << swept.status();
      collected += swept->blobs.deleted;
    }
  });
  std::mt19937 rng(7);
  std::vector<JobRecord> jobs;
  auto upload_then_record = [&](const std::string& content) {
    auto stored = blobs_->put(content);
    ASSERT_TRUE(stored.ok());
    std::this_thread::sleep_for(std::chrono::milliseconds(rng() % 15));
    jobs.push_back(record_job("acme", *stored, 0));
  };
  for (int i = 0; i < 60; ++i) {
    const std::string content = "upload " + std::to_string(i);
    if (i % 3 != 2) {
      upload_then_record(content);
      continue;
    }
    // An upload whose job is never made (its client went away after the commit), dated back
    // so that the collector may take it; then the same bytes uploaded again for a job, which
    // must re-date the blob if it is still there.
    auto stored = blobs_->put(content);
    ASSERT_TRUE(stored.ok());
    date_back(*blobs_, stored->digest, 3'600'000);  // may be taken already
    std::this_thread::sleep_for(std::chrono::milliseconds(rng() % 15));
    upload_then_record(content);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  done = true;
  collector.join();
  for (const JobRecord& j : jobs) {
    EXPECT_TRUE(blobs_->contains(j.scan_digest)) << "job " << j.id.value() << " lost its scan";
  }
  EXPECT_GT(collected.load(), 0) << "the collector did take the abandoned uploads";
}

// A version-1 job database (before retention) is brought to the current schema at open,
// keeping its jobs.
TEST(JobStoreMigration, VersionOneFileGainsTheRetentionColumn) {
  const fs::path dir = fs::temp_directory_path() / ("scanrig-migrate-" + random_hex(6));
  fs::create_directories(dir);
  const std::string path = (dir / "jobs.db").string();
  JobId id = JobId::generate();
  {
    SqliteJobStore store;
    ASSERT_TRUE(store.open(path).ok());
    JobRecord j;
    j.id = id;
    j.tenant = TenantId("acme");
    j.request_digest = "d";
    j.template_name = "mannequin";
    j.scan_digest = BlobDigest(std::string(64, 'a'));
    j.scan_size = 10;
    ASSERT_TRUE(store.insert_job(j).ok());
  }
  {  // what version 1 wrote: no files_deleted_ms, user_version 1
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db,
                           "DROP INDEX jobs_finished; ALTER TABLE jobs DROP COLUMN "
                           "files_deleted_ms; PRAGMA user_version=1;",
                           nullptr, nullptr, nullptr),
              SQLITE_OK)
        << sqlite3_errmsg(db);
    sqlite3_close(db);
  }
  SqliteJobStore store;
  ASSERT_TRUE(store.open(path).ok());
  auto found = store.find_job(id);
  ASSERT_TRUE(found.ok() && found->has_value()) << "the job survives the migration";
  auto updated = store.update_job(id, [](JobRecord& j) {
    j.files_deleted_ms = 42;
    return absl::OkStatus();
  });
  ASSERT_TRUE(updated.ok()) << updated.status();
  EXPECT_EQ((*store.find_job(id))->files_deleted_ms, 42);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace scanrig::service
