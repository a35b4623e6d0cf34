// BlobStore: digest verification, size limits, deduplication, no leftovers.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "proto/contract/sha256.h"
#include "server/blob_store.h"

namespace scanrig::service {
namespace {

namespace fs = std::filesystem;

TEST(Sha256Test, KnownVector) {
  EXPECT_EQ(sha256_of("abc").value(),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad")
      << "FIPS 180-2 test vector";
  Sha256 split;
  split.update("a");
  split.update("bc");
  EXPECT_EQ(split.finish(), sha256_of("abc")) << "incremental equals one-shot";
}

TEST(BlobStore, StoresVerifiesAndDeduplicates) {
  const fs::path dir = fs::temp_directory_path() / ("scanrig-blobs-" + random_hex(6));
  BlobStore blobs(dir.string());
  ASSERT_TRUE(blobs.init().ok());
  const std::string content(3 << 20, 'x');
  auto writer = blobs.begin_write(static_cast<int64_t>(content.size()));
  ASSERT_TRUE(writer.ok());
  for (size_t off = 0; off < content.size(); off += 1 << 20) {
    ASSERT_TRUE((*writer)->append(std::string_view(content).substr(off, 1 << 20)).ok());
  }
  auto stored = (*writer)->commit(sha256_of(content));
  ASSERT_TRUE(stored.ok()) << stored.status();
  EXPECT_FALSE(stored->already_stored) << "first copy is written";
  EXPECT_TRUE(blobs.contains(stored->digest)) << "the blob exists under its digest";
  auto again = blobs.put(content);
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(again->already_stored) << "the same content is not stored twice";
  EXPECT_EQ(blobs.count_blobs(), 1) << "one blob for identical content";
  EXPECT_EQ(blobs.count_temporary(), 0) << "no temporary file is left";

  auto reader = blobs.open(stored->digest);
  ASSERT_TRUE(reader.ok());
  ASSERT_TRUE((*reader)->seek(5).ok());
  auto piece = (*reader)->read(10);
  ASSERT_TRUE(piece.ok());
  EXPECT_EQ(*piece, content.substr(5, 10)) << "read after seek returns the right bytes";
  fs::remove_all(dir);
}

TEST(BlobStore, RejectsWrongDigestOversizeAndShortUploads) {
  const fs::path dir = fs::temp_directory_path() / ("scanrig-blobs-" + random_hex(6));
  BlobStore blobs(dir.string());
  ASSERT_TRUE(blobs.init().ok());
  {
    auto w = blobs.begin_write(3);
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE((*w)->append("abc").ok());
    auto r = (*w)->commit(sha256_of("abd"));
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << "digest mismatch";
  }
  {
    auto w = blobs.begin_write(2);
    ASSERT_TRUE(w.ok());
    EXPECT_EQ((*w)->append("abc").code(), absl::StatusCode::kResourceExhausted)
        << "more bytes than declared";
  }
  {
    auto w = blobs.begin_write(4);
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE((*w)->append("abc").ok());
    EXPECT_EQ((*w)->commit(sha256_of("abc")).status().code(), absl::StatusCode::kInvalidArgument)
        << "fewer bytes than declared";
  }
  EXPECT_EQ(blobs.count_blobs(), 0) << "nothing is stored after rejected uploads";
  EXPECT_EQ(blobs.count_temporary(), 0) << "rejected uploads leave no temporary file";
  fs::remove_all(dir);
}

}  // namespace
}  // namespace scanrig::service
