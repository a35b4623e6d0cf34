#include "imageio/image_file.h"

#include <dlfcn.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <mutex>

#include "imageio/oiio_plugin_api.h"

namespace scanrig {
namespace {

struct Plugin {
  ScanrigOiioWriteFn write = nullptr;
  ScanrigOiioReadFn read = nullptr;
  Status status = absl::OkStatus();
};

std::filesystem::path executable_dir() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::path() : exe.parent_path();
}

Plugin load_plugin() {
  std::vector<std::string> candidates;
  if (const char* env = std::getenv("SCANRIG_OIIO_PLUGIN"); env && *env) {
    candidates.push_back(env);
  } else {
    const std::filesystem::path beside = executable_dir() / "libscanrig_oiio_plugin.so";
    if (std::filesystem::exists(beside)) candidates.push_back(beside.string());
    candidates.push_back(SCANRIG_OIIO_PLUGIN_PATH);
  }
  Plugin plugin;
  std::string tried;
  for (const std::string& path : candidates) {
    void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      tried += "\n  " + path + ": " + ::dlerror();
      continue;
    }
    plugin.write = reinterpret_cast<ScanrigOiioWriteFn>(::dlsym(handle, kScanrigOiioWriteSymbol));
    plugin.read = reinterpret_cast<ScanrigOiioReadFn>(::dlsym(handle, kScanrigOiioReadSymbol));
    if (plugin.write && plugin.read) return plugin;
    tried += "\n  " + path + ": missing entry points";
  }
  plugin.status = absl::InternalError(
      "cannot load the OpenImageIO plug-in libscanrig_oiio_plugin.so (set SCANRIG_OIIO_PLUGIN):" +
      tried);
  return plugin;
}

// Loaded once per process, on first use; the handle stays open until exit.
const Plugin& plugin() {
  static const Plugin p = load_plugin();
  return p;
}

}  // namespace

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
