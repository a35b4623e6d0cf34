#include "core/file_io.h"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

namespace scanrig {

StatusOr<std::string> read_file(const std::string& path, int64_t max_bytes) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const bool regular = fs::is_regular_file(path, ec);
  if (ec || !fs::exists(path, ec)) {
    return absl::NotFoundError("cannot read '" + path + "': it does not exist");
  }
  if (fs::is_directory(path, ec)) {
    return absl::NotFoundError("cannot read '" + path + "': it is a directory");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError("cannot read '" + path + "': " + std::strerror(errno));
  std::string bytes;
  if (regular) {
    // The size first: a cap is checked before anything is read, and the string is sized once.
    const auto size = static_cast<int64_t>(fs::file_size(path, ec));
    if (ec) return absl::NotFoundError("cannot read '" + path + "': " + ec.message());
    if (size > max_bytes) {
      return absl::ResourceExhaustedError("'" + path + "' is " + std::to_string(size) +
                                          " bytes, over the cap of " + std::to_string(max_bytes));
    }
    bytes.resize(static_cast<size_t>(size));
    in.read(bytes.data(), static_cast<std::streamsize>(size));
    bytes.resize(static_cast<size_t>(in.gcount()));
  }
  // The rest: all of a pipe or a device (no size to check before reading), and the bytes of
  // /proc and /sys files, which report a size of 0.
  if (in) bytes.append(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  if (static_cast<int64_t>(bytes.size()) > max_bytes) {
    return absl::ResourceExhaustedError("'" + path + "' is over the cap of " +
                                        std::to_string(max_bytes) + " bytes");
  }
  if (in.bad()) return absl::NotFoundError("cannot read '" + path + "'");
  return bytes;
}

Status write_file(const std::string& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) {
    return absl::PermissionDeniedError("cannot write '" + path + "': " + std::strerror(errno));
  }
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) return absl::DataLossError("writing '" + path + "' failed");
  return absl::OkStatus();
}

Status write_file_atomically(const std::string& path, std::string_view bytes) {
  const std::string tmp = path + ".tmp";
  std::error_code ec;
  if (Status s = write_file(tmp, bytes); !s.ok()) {
    std::filesystem::remove(tmp, ec);
    return s;
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    return absl::PermissionDeniedError("cannot rename '" + tmp + "' to '" + path +
                                       "': " + ec.message());
  }
  return absl::OkStatus();
}

}  // namespace scanrig
