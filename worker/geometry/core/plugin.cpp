#include "core/plugin.h"

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>

namespace scanrig {
namespace {

std::filesystem::path executable_dir() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::path() : exe.parent_path();
}

}  // namespace

StatusOr<void*> open_plugin(const std::string& file_name, const char* env_var,
                            const std::string& build_path) {
  std::vector<std::string> candidates;
  if (const char* env = env_var ? std::getenv(env_var) : nullptr; env && *env) {
    candidates.push_back(env);
  } else {
    const std::filesystem::path dir = executable_dir();
    for (const std::filesystem::path& p : {dir / file_name, dir / ".." / "lib" / file_name}) {
      std::error_code ec;
      if (std::filesystem::exists(p, ec)) candidates.push_back(p.string());
    }
    if (!build_path.empty()) candidates.push_back(build_path);
  }
  std::string tried;
  for (const std::string& path : candidates) {
    if (void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL)) return handle;
    tried += "\n  " + path + ": " + ::dlerror();
  }
  if (candidates.empty()) tried = " (no candidate path exists)";
  return absl::InternalError("cannot load the plug-in " + file_name +
                             (env_var ? std::string(" (set ") + env_var + ")" : "") + ":" + tried);
}

void* plugin_symbol(void* handle, const char* symbol) { return ::dlsym(handle, symbol); }

}  // namespace scanrig
