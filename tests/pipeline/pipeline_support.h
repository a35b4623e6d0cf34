#pragma once
// Shared by the pipeline tests: a small synthetic subject on disk (synth/), the settings that
// keep a whole run to a few seconds, and picture statistics for the preview PNGs.
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "core/file_io.h"
#include "model/template.h"
#include "render/render.h"
#include "synth/synth.h"

namespace scanrig::testing {

/// A 2048^2 map, the adaptive mesh and 10^6 metric samples per level are what a production run
/// pays for; these overrides keep the stages (and every level up to 4) at a fraction of it.
inline constexpr const char* kFastPipelineSettings =
    R"({"map": {"resolution": 512}, "adaptive": {"enabled": false},
        "metrics": {"min_samples": 100000, "samples_per_face": 0.5}})";

/// Writes a ~30k-triangle subject of `tmpl` (scan.drc, landmarks.json, ...) into `dir`.
inline void write_small_subject(const Template& tmpl, const std::filesystem::path& dir,
                                uint64_t seed) {
  SynthSettings ss;
  ss.seed = seed;
  ss.target_triangles = 30'000;
  const StatusOr<Subject> subject = make_subject(tmpl, ss);
  ASSERT_TRUE(subject.ok()) << subject.status();
  const Status w = write_subject(*subject, tmpl.skeleton, dir.string());
  ASSERT_TRUE(w.ok()) << w;
}

/// A JSON file (report.json) parsed; a discarded value if it is missing or not JSON.
inline nlohmann::json read_json_file(const std::filesystem::path& path) {
  return nlohmann::json::parse(read_file(path.string()).value_or(""), nullptr, false);
}

/// Fraction of the pixels of columns [x0, x1) that differ from `background`.
inline double covered_fraction(const Image& image, Rgba8 background, int x0 = 0, int x1 = -1) {
  if (x1 < 0) x1 = image.width;
  int64_t covered = 0;
  for (int y = 0; y < image.height; ++y) {
    for (int x = x0; x < x1; ++x) {
      const Rgba8 p = image.at(x, y);
      covered += p.r != background.r || p.g != background.g || p.b != background.b;
    }
  }
  return static_cast<double>(covered) / (int64_t(x1 - x0) * image.height);
}

}  // namespace scanrig::testing
