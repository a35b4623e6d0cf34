#pragma once
// Plug-ins: shared libraries a binary opens on first use instead of linking, so that what only
// one command needs (OpenImageIO's 240 libraries, gRPC, Ceres) is not mapped and relocated by
// every process that starts. The `scanrig` CLI starts in about 25 ms instead of 60 this way
// (client/main.cpp), and most of the pipeline never loads OpenImageIO (imageio/).
#include <string>
#include <vector>

#include "core/status.h"

namespace scanrig {

/// Opens the plug-in `file_name` (e.g. "libscanrig_oiio_plugin.so") from the first of: the
/// file named by environment variable `env_var` (when set and non-empty; then only that), the
/// executable's own folder, its ../lib, and `build_path` (the build tree's copy, when given).
/// The handle stays open for the life of the process. Errors list every path tried and why.
StatusOr<void*> open_plugin(const std::string& file_name, const char* env_var,
                            const std::string& build_path = "");

/// The address of `symbol` in an open plug-in, or nullptr.
void* plugin_symbol(void* handle, const char* symbol);

}  // namespace scanrig
