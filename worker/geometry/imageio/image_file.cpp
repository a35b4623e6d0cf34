#include "imageio/image_file.h"

#include "absl/strings/str_cat.h"

#include <algorithm>
#include <filesystem>

#include "core/file_io.h"
#include "core/plugin.h"
#include "imageio/oiio_plugin_api.h"

namespace scanrig {
namespace {

struct Plugin {
  ScanrigOiioWriteFn write = nullptr;
  ScanrigOiioEncodeFn encode = nullptr;
  ScanrigOiioReadFn read = nullptr;
  Status status = absl::OkStatus();
};

Plugin load_plugin() {
  Plugin plugin;
  StatusOr<void*> handle =
      open_plugin("libscanrig_oiio_plugin.so", "SCANRIG_OIIO_PLUGIN", SCANRIG_OIIO_PLUGIN_PATH);
  if (!handle.ok()) {
    plugin.status = handle.status();
    return plugin;
  }
  plugin.write =
      reinterpret_cast<ScanrigOiioWriteFn>(plugin_symbol(*handle, kScanrigOiioWriteSymbol));
  plugin.encode =
      reinterpret_cast<ScanrigOiioEncodeFn>(plugin_symbol(*handle, kScanrigOiioEncodeSymbol));
  plugin.read = reinterpret_cast<ScanrigOiioReadFn>(plugin_symbol(*handle, kScanrigOiioReadSymbol));
  if (!plugin.write || !plugin.encode || !plugin.read) {
    plugin.status = absl::InternalError(
        "the OpenImageIO plug-in libscanrig_oiio_plugin.so lacks its entry points");
  }
  return plugin;
}

// Loaded once per process, on first use; the handle stays open until exit.
const Plugin& plugin() {
  static const Plugin p = load_plugin();
  return p;
}

}  // namespace

Status load_image_plugin() { return plugin().status; }

Status write_image_file(const std::string& path, const ImageBuffer& image) {
  if (image.expected_bytes() == 0 || image.data.size() != image.expected_bytes()) {
    return absl::InvalidArgumentError("cannot write " + path +
                                      ": the image is empty or its byte count is wrong");
  }
  const Plugin& p = plugin();
  SCANRIG_RETURN_IF_ERROR(p.status);
  std::string error;
  if (!p.write(path.c_str(), &image, &error)) {
    return absl::InternalError("writing image " + path + ": " + error);
  }
  return absl::OkStatus();
}

StatusOr<std::vector<uint8_t>> encode_image(const std::string& extension,
                                            const ImageBuffer& image) {
  if (image.expected_bytes() == 0 || image.data.size() != image.expected_bytes()) {
    return absl::InvalidArgumentError("cannot encode a " + extension +
                                      " image: it is empty or its byte count is wrong");
  }
  const Plugin& p = plugin();
  SCANRIG_RETURN_IF_ERROR(p.status);
  std::vector<uint8_t> bytes;
  std::string error;
  if (!p.encode(extension.c_str(), &image, &bytes, &error)) {
    return absl::InternalError("encoding a " + extension + " image: " + error);
  }
  if (bytes.empty()) return absl::InternalError("the " + extension + " image came out empty");
  return bytes;
}

namespace {

// An OpenEXR file's first header, walked before OpenEXR reads it: OpenEXR allocates each
// attribute's value at the size the file states, so a 54-byte file stating a huge one (found by
// fuzz_displacement) took 2 GB. Refused unless every attribute (name, type, int32 size, value)
// fits in the file and the header ends before the file does.
Status check_exr_header(const std::string& path, const std::string& b) {
  const Status bad = absl::InvalidArgumentError("image " + path + ": malformed OpenEXR header");
  if (b.size() < 8 || b.compare(0, 4, "\x76\x2f\x31\x01", 4) != 0) return absl::OkStatus();
  size_t at = 8;  // magic, version and flags
  for (int attributes = 0; attributes < 10000; ++attributes) {
    const size_t name_end = b.find('\0', at);
    if (name_end == std::string::npos) return bad;
    if (name_end == at) return absl::OkStatus();  // the empty name ends the header
    const size_t type_end = b.find('\0', name_end + 1);
    if (type_end == std::string::npos || b.size() - (type_end + 1) < 4) return bad;
    uint32_t size = 0;
    for (int k = 3; k >= 0; --k) size = (size << 8) | static_cast<uint8_t>(b[type_end + 1 + k]);
    at = type_end + 5;
    if (size > b.size() - at) return bad;
    at += size;
  }
  return bad;
}

// A PNG file's chunks, walked before libpng reads them: libpng allocates a text chunk at the
// length the file states, so a 480-byte file stating a 1.98 GB tEXt chunk (found by
// fuzz_displacement) took 2 GB. Refused unless every chunk up to IEND fits in the file.
Status check_png_chunks(const std::string& path, const std::string& b) {
  if (b.size() < 8 || b.compare(0, 8, "\x89PNG\r\n\x1a\n", 8) != 0) return absl::OkStatus();
  size_t at = 8;
  while (b.size() - at >= 12) {
    uint32_t length = 0;
    for (int k = 0; k < 4; ++k) length = (length << 8) | static_cast<uint8_t>(b[at + k]);
    const std::string type = b.substr(at + 4, 4);
    if (length > b.size() - at - 12) {
      return absl::InvalidArgumentError(
          absl::StrCat("image ", path, ": malformed PNG: chunk '", type, "' states ", length,
                       " bytes, the file has ", b.size() - at - 12, " left"));
    }
    at += 12 + static_cast<size_t>(length);
    if (type == "IEND") break;
  }
  return absl::OkStatus();
}

// The headers the image libraries would allocate from, checked against the file's size.
Status check_headers(const std::string& path) {
  const StatusOr<std::string> bytes = read_file(path);
  if (!bytes.ok()) return bytes.status();
  SCANRIG_RETURN_IF_ERROR(check_exr_header(path, *bytes));
  return check_png_chunks(path, *bytes);
}

}  // namespace

StatusOr<ImageBuffer> read_image_file(const std::string& path, PixelType type,
                                      const ImageReadLimits& limits) {
  if (!std::filesystem::exists(path)) {
    return absl::NotFoundError("image " + path + " does not exist");
  }
  SCANRIG_RETURN_IF_ERROR(check_headers(path));
  const Plugin& p = plugin();
  SCANRIG_RETURN_IF_ERROR(p.status);
  std::error_code ec;
  const double file_bytes = static_cast<double>(std::filesystem::file_size(path, ec));
  const int64_t max_texels = std::min<int64_t>(
      limits.max_texels, static_cast<int64_t>(limits.max_texels_per_file_byte * file_bytes));
  ImageBuffer image;
  std::string error;
  if (!p.read(path.c_str(), static_cast<int>(type), max_texels, limits.max_channels, &image,
              &error)) {
    return absl::InvalidArgumentError("cannot read image " + path + ": " + error + " (at most " +
                                      std::to_string(max_texels) + " texels for a file of " +
                                      std::to_string(static_cast<int64_t>(file_bytes)) + " bytes)");
  }
  return image;
}

}  // namespace scanrig
