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
  } else {  // a pipe or a device: no size to check before reading
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    if (static_cast<int64_t>(bytes.size()) > max_bytes) {
      return absl::ResourceExhaustedError("'" + path + "' is over the cap of " +
                                          std::to_string(max_bytes) + " bytes");
    }
  }
  if (in.bad()) return absl::NotFoundError("cannot read '" + path + "'");
  return bytes;
}

Status write_file_atomically(const std::string& path, const void* data, size_t size) {
  namespace fs = std::filesystem;
  const std::string tmp = path + ".partial";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
    if (!out.flush()) {
      return absl::InternalError("cannot write '" + tmp + "': " + std::strerror(errno));
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    return absl::InternalError("cannot write '" + path + "': " + ec.message());
  }
  return absl::OkStatus();
}

}  // namespace scanrig
