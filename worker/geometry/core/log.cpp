#include "core/log.h"

#include <spdlog/spdlog.h>

#include <cstdio>

namespace scanrig {

Status set_log_level(std::string_view level) {
  const spdlog::level::level_enum parsed = spdlog::level::from_str(std::string(level));
  // from_str maps anything unknown to "off"; only accept "off" when it was asked for.
  if (parsed == spdlog::level::off && level != "off") {
    return absl::InvalidArgumentError("unknown log level '" + std::string(level) +
                                      "' (use trace, debug, info, warn, error, critical, off)");
  }
  spdlog::set_level(parsed);
  return absl::OkStatus();
}

bool set_log_level_or_complain(std::string_view level, std::string_view program) {
  const Status s = set_log_level(level);
  if (!s.ok()) {
    std::fprintf(stderr, "%s: %s\n", std::string(program).c_str(),
                 std::string(s.message()).c_str());
  }
  return s.ok();
}

void set_log_context(const std::string& tag) {
  const std::string prefix = tag.empty() ? "" : tag + " ";
  spdlog::set_pattern("[%Y-%m-%d %H:%M:%S.%e] [%^%l%$] " + prefix + "%v");
}

}  // namespace scanrig
