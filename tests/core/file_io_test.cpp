#include "core/file_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace scanrig {
namespace {

namespace fs = std::filesystem;

TEST(FileIo, WritesAtomicallyAndReadsBack) {
  const fs::path dir = fs::path(::testing::TempDir()) / "file_io_test";
  fs::create_directories(dir);
  const std::string path = (dir / "bytes.bin").string();
  const std::string bytes("\x89PNG\r\n\x1a\n\0tail", 13);
  ASSERT_TRUE(write_file_atomically(path, bytes.data(), bytes.size()).ok());
  const StatusOr<std::string> back = read_file(path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(*back, bytes) << "every byte, the zero included";
  EXPECT_FALSE(fs::exists(path + ".partial")) << "the temporary name is renamed away";
  ASSERT_TRUE(write_file_atomically(path, "ab", 2).ok());
  EXPECT_EQ(read_file(path).value(), "ab") << "an existing file is replaced, not appended to";
  EXPECT_EQ(read_file(path, 1).status().code(), absl::StatusCode::kResourceExhausted);
}

TEST(FileIo, WritingIntoAMissingFolderFails) {
  const fs::path path = fs::path(::testing::TempDir()) / "no_such_folder_here" / "x.bin";
  const Status s = write_file_atomically(path.string(), "x", 1);
  EXPECT_EQ(s.code(), absl::StatusCode::kInternal);
  EXPECT_NE(std::string(s.message()).find("cannot write"), std::string::npos) << s;
}

}  // namespace
}  // namespace scanrig
