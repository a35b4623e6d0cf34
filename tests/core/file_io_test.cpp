#include "core/file_io.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

namespace scanrig {
namespace {

namespace fs = std::filesystem;

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::path(testing::TempDir()) / ("file_io_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir / name;
}

TEST(FileIo, WrittenBytesReadBackWholeIncludingNulBytes) {
  const std::string path = scratch("bytes.bin").string();
  const std::string bytes = std::string("a\0b\nc", 5) + std::string(100000, 'x');
  ASSERT_TRUE(write_file(path, bytes).ok());
  const StatusOr<std::string> back = read_file(path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(*back, bytes);
  ASSERT_TRUE(write_file(path, "short").ok());
  EXPECT_EQ(read_file(path).value(), "short") << "write_file truncates";
}

TEST(FileIo, TheCapIsCheckedBeforeReading) {
  const std::string path = scratch("capped.txt").string();
  ASSERT_TRUE(write_file(path, std::string(1000, 'y')).ok());
  EXPECT_TRUE(read_file(path, 1000).ok());
  const StatusOr<std::string> over = read_file(path, 999);
  EXPECT_EQ(over.status().code(), absl::StatusCode::kResourceExhausted) << over.status();
  EXPECT_NE(over.status().message().find("1000 bytes"), std::string::npos) << over.status();
}

TEST(FileIo, FilesThatReportNoSizeAreReadToTheEnd) {
  // /proc files are regular files of size 0 to stat(); their bytes come when read.
  const StatusOr<std::string> stat = read_file("/proc/self/stat");
  ASSERT_TRUE(stat.ok()) << stat.status();
  EXPECT_NE(stat->find(std::to_string(::getpid()) + " ("), std::string::npos) << *stat;
}

TEST(FileIo, MissingFilesAndUnwritablePathsAreClearErrors) {
  const std::string missing = scratch("missing.txt").string();
  const StatusOr<std::string> read = read_file(missing);
  EXPECT_EQ(read.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(read.status().message().find(missing), std::string::npos) << read.status();
  const std::string nowhere = scratch("no_such_dir").string() + "/file.txt";
  const Status write = write_file(nowhere, "x");
  EXPECT_EQ(write.code(), absl::StatusCode::kPermissionDenied) << write;
  EXPECT_NE(write.message().find(nowhere), std::string::npos) << write;
  EXPECT_EQ(write_file_atomically(nowhere, "x").code(), absl::StatusCode::kPermissionDenied);
}

TEST(FileIo, AtomicWriteOfRawBytesKeepsEveryByte) {
  const std::string path = scratch("raw.bin").string();
  const std::string bytes("\x89PNG\r\n\x1a\n\0tail", 13);
  ASSERT_TRUE(write_file_atomically(path, bytes.data(), bytes.size()).ok());
  EXPECT_EQ(read_file(path).value(), bytes) << "every byte, the zero included";
  ASSERT_TRUE(write_file_atomically(path, "ab", 2).ok());
  EXPECT_EQ(read_file(path).value(), "ab") << "an existing file is replaced, not appended to";
}

TEST(FileIo, AtomicWriteReplacesTheFileAndLeavesNoTemporary) {
  const std::string path = scratch("report.json").string();
  ASSERT_TRUE(write_file_atomically(path, "{\"old\": 1}").ok());
  ASSERT_TRUE(write_file_atomically(path, "{\"new\": 2}").ok());
  EXPECT_EQ(read_file(path).value(), "{\"new\": 2}");
  EXPECT_FALSE(fs::exists(path + ".tmp"));
}

}  // namespace
}  // namespace scanrig
