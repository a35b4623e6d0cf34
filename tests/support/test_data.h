#pragma once
// Where tests find real data (../shared/data). Tests that need it skip with a clear message
// when it is absent, as it is in a user's fresh checkout.
#include <cstdlib>
#include <filesystem>
#include <optional>

namespace scanrig::testing {

/// $SCANRIG_SHARED_DATA if set, else the configured SCANRIG_SHARED_DATA_DIR, if it exists.
inline std::optional<std::filesystem::path> shared_data_dir() {
  if (const char* env = std::getenv("SCANRIG_SHARED_DATA"); env && *env) {
    if (std::filesystem::is_directory(env)) return std::filesystem::path(env);
    return std::nullopt;
  }
#ifdef SCANRIG_SHARED_DATA_DIR
  if (std::filesystem::is_directory(SCANRIG_SHARED_DATA_DIR)) {
    return std::filesystem::path(SCANRIG_SHARED_DATA_DIR);
  }
#endif
  return std::nullopt;
}

}  // namespace scanrig::testing

/// In a TEST body: binds `dir` to ../shared/data, or skips the test saying why.
#define SCANRIG_SHARED_DATA_OR_SKIP(dir)                                             \
  const auto dir##_opt = ::scanrig::testing::shared_data_dir();                      \
  if (!dir##_opt) {                                                                  \
    GTEST_SKIP() << "../shared/data is absent (set SCANRIG_SHARED_DATA to a copy); " \
                    "this test needs real scans";                                    \
  }                                                                                  \
  const std::filesystem::path dir = *dir##_opt
