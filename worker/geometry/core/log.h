#pragma once
// Logging for every scanrig binary goes through spdlog. This header is light; include
// <spdlog/spdlog.h> in the .cpp that logs.
#include <string>
#include <string_view>

#include "core/status.h"

namespace scanrig {

/// Sets the global level from "trace", "debug", "info", "warn", "error", "critical" or "off".
Status set_log_level(std::string_view level);

/// set_log_level for a daemon's --log-level: false, with "PROGRAM: why" on stderr, when the
/// level is unknown (the daemon then exits 2).
bool set_log_level_or_complain(std::string_view level, std::string_view program);

/// Sets a context tag that prefixes every following line of this process ("job=ab12 "), so a
/// job's work can be followed through the logs. An empty tag removes it.
void set_log_context(const std::string& tag);

}  // namespace scanrig
