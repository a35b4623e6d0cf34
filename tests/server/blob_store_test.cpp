// The BlobStore contract on both stores (a folder, PostgreSQL): digest verification, size
// limits, deduplication, no leftovers, reads across chunks, collection; PostgreSQL's chunks and
// its commit racing a collection.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>

#include "proto/contract/sha256.h"
#include "server/blob_store.h"
#include "server/pg_blob_store.h"
#include "server/pg_job_store.h"
#include "server/retention.h"
#include "support/throwaway_postgres.h"

namespace scanrig::service {
namespace {

namespace fs = std::filesystem;

int64_t unix_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// Bytes that differ from position to position, so that a read from the wrong offset shows.
std::string patterned(size_t n, uint32_t seed) {
  std::string s(n, '\0');
  uint32_t x = seed * 2654435761u + 1;
  for (char& c : s) {
    x = x * 1664525u + 1013904223u;
    c = static_cast<char>(x >> 24);
  }
  return s;
}

TEST(Sha256Test, KnownVector) {
  EXPECT_EQ(sha256_of("abc").value(),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad")
      << "FIPS 180-2 test vector";
  Sha256 split;
  split.update("a");
  split.update("bc");
  EXPECT_EQ(split.finish(), sha256_of("abc")) << "incremental equals one-shot";
}

class BlobStoreContract : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("scanrig-blobs-" + random_hex(6));
    if (GetParam() == "files") {
      auto files = std::make_unique<FileBlobStore>(dir_.string());
      ASSERT_TRUE(files->init().ok());
      blobs_ = std::move(files);
      return;
    }
    auto& pg = testing::ThrowawayPostgres::shared();
    if (!pg.ok()) GTEST_SKIP() << pg.why();
    conninfo_ = pg.conninfo(pg.create_database());
    auto db = std::make_unique<PgBlobStore>();
    const Status connected = db->connect(conninfo_);
    ASSERT_TRUE(connected.ok()) << connected;
    blobs_ = std::move(db);
  }
  void TearDown() override { fs::remove_all(dir_); }

  BlobStore& blobs() { return *blobs_; }

  fs::path dir_;
  std::string conninfo_;  ///< PostgreSQL only
  std::unique_ptr<BlobStore> blobs_;
};

INSTANTIATE_TEST_SUITE_P(Stores, BlobStoreContract,
                         ::testing::Values(std::string("files"), std::string("postgres")),
                         [](const auto& kind) { return kind.param; });

TEST_P(BlobStoreContract, StoresVerifiesAndDeduplicates) {
  const std::string content(3 << 20, 'x');
  auto writer = blobs().begin_write(static_cast<int64_t>(content.size()));
  ASSERT_TRUE(writer.ok());
  for (size_t off = 0; off < content.size(); off += 1 << 20) {
    ASSERT_TRUE((*writer)->append(std::string_view(content).substr(off, 1 << 20)).ok());
  }
  auto stored = (*writer)->commit(sha256_of(content));
  ASSERT_TRUE(stored.ok()) << stored.status();
  EXPECT_FALSE(stored->already_stored) << "first copy is written";
  EXPECT_TRUE(blobs().contains(stored->digest)) << "the blob exists under its digest";
  auto again = blobs().put(content);
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(again->already_stored) << "the same content is not stored twice";
  EXPECT_EQ(blobs().count_blobs(), 1) << "one blob for identical content";
  EXPECT_EQ(blobs().count_temporary(), 0) << "no temporary file is left";
  EXPECT_EQ(blobs().stored_bytes(), 3 << 20);

  auto reader = blobs().open(stored->digest);
  ASSERT_TRUE(reader.ok());
  ASSERT_TRUE((*reader)->seek(5).ok());
  auto piece = (*reader)->read(10);
  ASSERT_TRUE(piece.ok());
  EXPECT_EQ(*piece, content.substr(5, 10)) << "read after seek returns the right bytes";
}

TEST_P(BlobStoreContract, RejectsWrongDigestOversizeAndShortUploads) {
  {
    auto w = blobs().begin_write(3);
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE((*w)->append("abc").ok());
    auto r = (*w)->commit(sha256_of("abd"));
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << "digest mismatch";
  }
  {
    auto w = blobs().begin_write(2);
    ASSERT_TRUE(w.ok());
    EXPECT_EQ((*w)->append("abc").code(), absl::StatusCode::kResourceExhausted)
        << "more bytes than declared";
  }
  {
    auto w = blobs().begin_write(4);
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE((*w)->append("abc").ok());
    EXPECT_EQ((*w)->commit(sha256_of("abc")).status().code(), absl::StatusCode::kInvalidArgument)
        << "fewer bytes than declared";
  }
  {
    // Several chunks written before the digest turns out wrong at the end.
    const std::string big = patterned((2 << 20) + 77, 1);
    auto w = blobs().begin_write(static_cast<int64_t>(big.size()));
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE((*w)->append(big).ok());
    EXPECT_EQ((*w)->commit(sha256_of("not it")).status().code(),
              absl::StatusCode::kInvalidArgument);
  }
  {
    auto w = blobs().begin_write(3 << 20);  // abandoned half-way
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE((*w)->append(patterned(3 << 19, 2)).ok());
  }
  EXPECT_EQ(blobs().count_blobs(), 0) << "nothing is stored after rejected uploads";
  EXPECT_EQ(blobs().count_temporary(), 0) << "rejected uploads leave nothing behind";
  EXPECT_EQ(blobs().stored_bytes(), 0);
}

TEST_P(BlobStoreContract, ReadsAcrossChunksInAnySteps) {
  const std::string content = patterned((3 << 20) + 12345, 3);
  auto writer = blobs().begin_write(static_cast<int64_t>(content.size()));
  ASSERT_TRUE(writer.ok());
  // Appends of odd sizes: the chunks do not line up with them.
  for (size_t off = 0, step = 1; off < content.size(); off += step, step = step * 3 + 7) {
    ASSERT_TRUE((*writer)->append(std::string_view(content).substr(off, step)).ok());
  }
  auto stored = (*writer)->commit(sha256_of(content));
  ASSERT_TRUE(stored.ok()) << stored.status();
  auto size = blobs().size_of(stored->digest);
  ASSERT_TRUE(size.ok());
  EXPECT_EQ(*size, static_cast<int64_t>(content.size()));
  auto reader = blobs().open(stored->digest);
  ASSERT_TRUE(reader.ok());
  std::string whole;
  while (true) {
    auto piece = (*reader)->read(700'001);
    ASSERT_TRUE(piece.ok()) << piece.status();
    if (piece->empty()) break;
    whole += *piece;
  }
  EXPECT_TRUE(whole == content) << "streamed back whole, byte for byte";
  const int64_t across = (2 << 20) - 3;  // the last bytes of chunk 1, then chunk 2's
  ASSERT_TRUE((*reader)->seek(across).ok());
  std::string got;
  while (got.size() < 8) {
    auto piece = (*reader)->read(8 - got.size());
    ASSERT_TRUE(piece.ok() && !piece->empty());
    got += *piece;
  }
  EXPECT_EQ(got, content.substr(static_cast<size_t>(across), 8)) << "a seek into a chunk";
  EXPECT_EQ(blobs().open(sha256_of("never stored")).status().code(), absl::StatusCode::kNotFound);
}

TEST_P(BlobStoreContract, CollectsOnlyOldUnreferencedBlobsAndARecommitRedates) {
  auto kept = blobs().put("a live job's scan");
  auto orphan = blobs().put(patterned((1 << 20) + 5, 4));
  auto recommitted = blobs().put("committed again just now");
  ASSERT_TRUE(kept.ok() && orphan.ok() && recommitted.ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const int64_t cut = unix_ms();
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(blobs().put("committed again just now").ok());
  auto fresh = blobs().put("uploaded after the cut");
  ASSERT_TRUE(fresh.ok());
  auto report = blobs().collect({kept->digest.value()}, cut);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->examined, 4);
  EXPECT_EQ(report->deleted, 1) << "only the old orphan";
  EXPECT_EQ(report->spared_recent, 2) << "the recommitted blob and the fresh one";
  EXPECT_EQ(report->bytes_freed, (1 << 20) + 5);
  EXPECT_TRUE(blobs().contains(kept->digest));
  EXPECT_FALSE(blobs().contains(orphan->digest));
  EXPECT_TRUE(blobs().contains(recommitted->digest));
  EXPECT_TRUE(blobs().contains(fresh->digest));
  EXPECT_EQ(blobs().count_temporary(), 0) << "the orphan's chunks went with it";
  EXPECT_EQ(blobs().stored_bytes(), static_cast<int64_t>(17 + 24 + 22));
}

// PostgreSQL: a blob is a list of content-addressed chunks, shared between blobs and front ends.
TEST(PgBlobStore, ChunksAreSharedAndACommitNeverNamesACollectedChunk) {
  auto& pg = testing::ThrowawayPostgres::shared();
  if (!pg.ok()) GTEST_SKIP() << pg.why();
  const std::string conninfo = pg.conninfo(pg.create_database());
  PgBlobStore a, b;  // two front ends
  ASSERT_TRUE(a.connect(conninfo).ok());
  ASSERT_TRUE(b.connect(conninfo).ok());
  const std::string head = patterned(kPgBlobChunkBytes, 5);
  auto one = a.put(head + "tail one");
  auto two = b.put(head + "tail two");
  ASSERT_TRUE(one.ok() && two.ok());
  auto reader = b.open(one->digest);
  ASSERT_TRUE(reader.ok()) << "a blob written through one front end is read through another";
  ASSERT_TRUE((*reader)->seek(kPgBlobChunkBytes).ok());
  EXPECT_EQ(*(*reader)->read(100), "tail one");

  // An upload whose first chunk the collector takes (it is not named yet and, by a cut in
  // the future, old enough) fails its commit instead of naming a missing chunk.
  const std::string content = patterned((1 << 20) + 10, 6);
  auto w = a.begin_write(static_cast<int64_t>(content.size()));
  ASSERT_TRUE(w.ok());
  ASSERT_TRUE((*w)->append(std::string_view(content).substr(0, 1 << 20)).ok());
  EXPECT_EQ(b.count_temporary(), 1) << "the first chunk, written, not yet named";
  ASSERT_TRUE(b.collect({one->digest.value(), two->digest.value()}, unix_ms() + 60'000).ok());
  ASSERT_TRUE((*w)->append(std::string_view(content).substr(1 << 20)).ok());
  auto committed = (*w)->commit(sha256_of(content));
  EXPECT_EQ(committed.status().code(), absl::StatusCode::kUnavailable) << committed.status();
  EXPECT_FALSE(a.contains(sha256_of(content))) << "no blob names a missing chunk";
  EXPECT_TRUE(a.contains(one->digest) && a.contains(two->digest)) << "kept blobs stay";
  auto again = a.put(content);
  ASSERT_TRUE(again.ok()) << "uploading it again works: " << again.status();
}

// Retention over the PostgreSQL job store and blob store together: the sweep deletes what no
// job keeps and what retention let go, and keeps a live job's scan.
TEST(PgBlobStore, RetentionSweepOverPostgresStores) {
  auto& pg = testing::ThrowawayPostgres::shared();
  if (!pg.ok()) GTEST_SKIP() << pg.why();
  const std::string conninfo = pg.conninfo(pg.create_database());
  PgJobStore jobs;
  PgBlobStore blobs;
  ASSERT_TRUE(jobs.open(conninfo).ok());
  ASSERT_TRUE(blobs.connect(conninfo).ok());
  auto make_job = [&](const BlobWriteResult& scan, int64_t finished_ms) {
    JobRecord j;
    j.id = JobId::generate();
    j.tenant = TenantId("acme");
    j.request_digest = "d";
    j.template_name = "mannequin";
    j.scan_digest = scan.digest;
    j.scan_size = scan.size;
    j.created_ms = j.updated_ms = 1000;
    if (finished_ms > 0) {
      j.state = JobState::kSucceeded;
      j.finished_ms = finished_ms;
    }
    EXPECT_TRUE(jobs.insert_job(j).ok());
  };
  auto live = blobs.put("the scan of a queued job");
  auto expired = blobs.put("the scan of a job finished long ago");
  auto orphan = blobs.put("an upload no job names");
  ASSERT_TRUE(live.ok() && expired.ok() && orphan.ok());
  const int64_t now = unix_ms();
  make_job(*live, 0);
  make_job(*expired, now - 10 * kDayMs);
  RetentionSettings r;
  r.defaults.files_ms = kDayMs;
  r.blob_grace_ms = 60'000;
  // Swept as if an hour later, so that the blobs are past the grace.
  auto swept = sweep_storage(jobs, blobs, r, now + 3'600'000);
  ASSERT_TRUE(swept.ok()) << swept.status();
  EXPECT_EQ(swept->jobs_files_deleted, 1);
  EXPECT_EQ(swept->blobs.deleted, 2) << "the expired job's scan and the orphan";
  EXPECT_TRUE(blobs.contains(live->digest));
  EXPECT_FALSE(blobs.contains(expired->digest));
  EXPECT_FALSE(blobs.contains(orphan->digest));
  EXPECT_EQ(blobs.count_temporary(), 0);
}

}  // namespace
}  // namespace scanrig::service
