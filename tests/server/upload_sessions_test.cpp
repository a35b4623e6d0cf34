// Resumable uploads over a real SqliteJobStore and BlobStore in a temporary folder, no network
// (server/upload_sessions.h): offsets, resumption, the digest check before the job, tenant
// isolation, the size and slot caps, idle sessions dropped with their bytes.
#include "server/upload_sessions.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "proto/contract/sha256.h"
#include "server/blob_store.h"
#include "server/sqlite_job_store.h"
#include "server/storage_budget.h"

namespace scanrig::service {
namespace {

namespace fs = std::filesystem;

class UploadSessionsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("scanrig-uploads-" + random_hex(6));
    fs::create_directories(dir_);
    ASSERT_TRUE(store_.open((dir_ / "jobs.db").string()).ok());
    blobs_ = std::make_unique<FileBlobStore>((dir_ / "blobs").string());
    ASSERT_TRUE(blobs_->init().ok());
    queue_ = std::make_unique<JobQueue>(store_, clock_, QueueSettings{});
    storage_ = std::make_unique<StorageBudget>(*blobs_, store_, 0, 0);
    limits_.max_scan_bytes = 1000;
    limits_.max_concurrent_uploads_per_tenant = 2;
    limits_.upload_session_idle_ms = 60'000;
    uploads_ = std::make_unique<UploadSessions>(*queue_, *blobs_, *storage_, slots_, limits_,
                                                std::vector<std::string>{"mannequin"}, clock_);
  }
  void TearDown() override {
    uploads_.reset();
    fs::remove_all(dir_);
  }

  SubmitSpec spec_for(const std::string& scan) const {
    SubmitSpec s;
    s.template_name = "mannequin";
    s.landmarks_json = R"({"points": {"l_elbow": [0, 1, 0]}})";
    s.scan_digest = sha256_of(scan);
    s.scan_size = static_cast<int64_t>(scan.size());
    return s;
  }
  UploadId create(const Principal& who, const std::string& scan) {
    auto made = uploads_->create(who, spec_for(scan));
    EXPECT_TRUE(made.ok()) << made.status();
    return made.ok() && made->upload ? made->upload->id : UploadId();
  }

  fs::path dir_;
  SqliteJobStore store_;
  ManualClock clock_;
  std::unique_ptr<FileBlobStore> blobs_;
  std::unique_ptr<JobQueue> queue_;
  std::unique_ptr<StorageBudget> storage_;
  StreamSlots slots_{"uploads", 2};
  ServiceLimits limits_;
  std::unique_ptr<UploadSessions> uploads_;
  const Principal a_{TenantId("a"), Role::kClient};
  const Principal b_{TenantId("b"), Role::kClient};
};

TEST_F(UploadSessionsTest, ResumesFromTheCommittedOffsetAndQueuesTheJob) {
  const std::string scan(700, 's');
  const UploadId id = create(a_, scan);
  {
    auto app = uploads_->begin_append(a_, id, 0);
    ASSERT_TRUE(app.ok()) << app.status();
    ASSERT_TRUE(app->append(std::string_view(scan).substr(0, 300)).ok());
    // Only one append at a time.
    EXPECT_EQ(uploads_->begin_append(a_, id, 300).status().code(), absl::StatusCode::kAborted);
  }  // the connection dropped here: the 300 bytes stay
  auto info = uploads_->get(a_, id);
  ASSERT_TRUE(info.ok());
  EXPECT_EQ(info->committed_bytes, 300);
  EXPECT_EQ(info->size, 700);
  EXPECT_EQ(uploads_->begin_append(a_, id, 0).status().code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(uploads_->finish(a_, id).status().code(), absl::StatusCode::kFailedPrecondition);
  {
    auto app = uploads_->begin_append(a_, id, 300);
    ASSERT_TRUE(app.ok()) << app.status();
    EXPECT_EQ(app->append(std::string(401, 'x')).code(), absl::StatusCode::kResourceExhausted);
    ASSERT_TRUE(app->append(std::string_view(scan).substr(300)).ok());
  }
  auto job = uploads_->finish(a_, id);
  ASSERT_TRUE(job.ok()) << job.status();
  EXPECT_EQ(job->job.state, JobState::kQueued);
  EXPECT_EQ(job->job.tenant, a_.tenant);
  EXPECT_TRUE(blobs_->contains(sha256_of(scan)));
  EXPECT_EQ(uploads_->get(a_, id).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(slots_.in_use(a_.tenant), 0);
}

TEST_F(UploadSessionsTest, AWrongDigestCreatesNoJobAndStoresNothing) {
  SubmitSpec spec = spec_for("the declared scan");
  auto made = uploads_->create(a_, spec);
  ASSERT_TRUE(made.ok());
  const UploadId id = made->upload->id;
  {
    auto app = uploads_->begin_append(a_, id, 0);
    ASSERT_TRUE(app.ok());
    ASSERT_TRUE(app->append("another scan here").ok());  // same size, other bytes
  }
  auto info = uploads_->get(a_, id);
  ASSERT_TRUE(info.ok());
  ASSERT_EQ(info->committed_bytes, info->size);
  EXPECT_EQ(uploads_->finish(a_, id).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(blobs_->count_blobs(), 0);
  EXPECT_EQ(blobs_->count_temporary(), 0);
  std::string next;
  auto jobs = queue_->list(a_, std::nullopt, 10, "", &next);
  ASSERT_TRUE(jobs.ok());
  EXPECT_TRUE(jobs->empty());
}

TEST_F(UploadSessionsTest, AnotherTenantsUploadIsNotFoundLikeAMissingOne) {
  const UploadId id = create(a_, "scan bytes");
  const auto missing = uploads_->get(b_, UploadId("u-0123"));
  const auto other = uploads_->get(b_, id);
  EXPECT_EQ(other.status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(uploads_->begin_append(b_, id, 0).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(uploads_->finish(b_, id).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(uploads_->abort(b_, id).code(), absl::StatusCode::kNotFound);
  EXPECT_TRUE(uploads_->get(a_, id).ok());
  const Principal op{TenantId("ops"), Role::kOperator};
  EXPECT_TRUE(uploads_->get(op, id).ok());
}

TEST_F(UploadSessionsTest, OversizeAndSlotCapsAreRefusedBeforeAnythingIsStored) {
  SubmitSpec big = spec_for(std::string(1001, 'b'));
  EXPECT_EQ(uploads_->create(a_, big).status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(blobs_->count_temporary(), 0);
  create(a_, "one");
  create(a_, "two");
  EXPECT_EQ(uploads_->create(a_, spec_for("three")).status().code(),
            absl::StatusCode::kResourceExhausted);
  EXPECT_TRUE(uploads_->create(b_, spec_for("three")).ok());  // per tenant
}

TEST_F(UploadSessionsTest, IdleSessionsAreDroppedWithTheirBytes) {
  const UploadId id = create(a_, "a scan of some bytes");
  {
    auto app = uploads_->begin_append(a_, id, 0);
    ASSERT_TRUE(app.ok());
    ASSERT_TRUE(app->append("a scan").ok());
  }
  EXPECT_EQ(blobs_->count_temporary(), 1);
  clock_.advance_ms(59'000);
  EXPECT_EQ(uploads_->sweep_idle(), 0);
  clock_.advance_ms(2'000);
  EXPECT_EQ(uploads_->sweep_idle(), 1);
  EXPECT_EQ(uploads_->get(a_, id).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(blobs_->count_temporary(), 0);
  EXPECT_EQ(slots_.in_use(a_.tenant), 0);
}

}  // namespace
}  // namespace scanrig::service
