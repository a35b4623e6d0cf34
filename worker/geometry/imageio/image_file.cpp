#include "imageio/image_file.h"

#include <filesystem>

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

StatusOr<ImageBuffer> read_image_file(const std::string& path, PixelType type,
                                      const ImageReadLimits& limits) {
  if (!std::filesystem::exists(path)) {
    return absl::NotFoundError("image " + path + " does not exist");
  }
  const Plugin& p = plugin();
  SCANRIG_RETURN_IF_ERROR(p.status);
  ImageBuffer image;
  std::string error;
  if (!p.read(path.c_str(), static_cast<int>(type), limits.max_texels, limits.max_channels, &image,
              &error)) {
    return absl::InvalidArgumentError("cannot read image " + path + ": " + error);
  }
  return image;
}

}  // namespace scanrig
