#include "pipeline/verdict.h"

#include <cmath>
#include <cstdio>

#include "absl/strings/str_cat.h"
#include "fit/fit.h"
#include "map/map_scan.h"
#include "metrics/surface_distance.h"

namespace scanrig {
namespace {

std::string percent(double f) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f %%", 100 * f);
  return buf;
}

std::string millimetres(double m) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f mm", 1e3 * m);
  return buf;
}

}  // namespace

FitVerdict judge_fit(const VerdictSettings& s, const FitReport& fit, const MapReport* map,
                     const MetricReport* level, int level_index) {
  FitVerdict v;
  auto fail = [&](const std::string& why) {
    v.poor_fit = true;
    v.reason += (v.reason.empty() ? "" : "; ") + why;
  };
  if (fit.poor_fit) fail("fit: " + fit.poor_fit_reason);
  if (map && s.max_unmapped_area_fraction > 0 &&
      map->unmapped_area_fraction > s.max_unmapped_area_fraction) {
    fail(absl::StrCat(percent(map->unmapped_area_fraction),
                      " of the scan's area is outside every normal volume (at most ",
                      percent(s.max_unmapped_area_fraction), ")"));
  }
  if (!level) return v;
  v.level = level_index;
  const std::string at = absl::StrCat("L", level_index, " ");
  const DirectionalDistance& back = level->backward;
  if (s.min_coverage_5mm > 0 && back.within_5mm_fraction < s.min_coverage_5mm) {
    fail(absl::StrCat(at, "covers ", percent(back.within_5mm_fraction),
                      " of the scan within 5 mm (at least ", percent(s.min_coverage_5mm), ")"));
  }
  if (s.min_coverage_1mm > 0 && back.within_1mm_fraction < s.min_coverage_1mm) {
    fail(absl::StrCat(at, "covers ", percent(back.within_1mm_fraction),
                      " of the scan within 1 mm (at least ", percent(s.min_coverage_1mm), ")"));
  }
  const std::pair<const char*, const DirectionalDistance*> directions[] = {
      {"reconstruction -> scan", &level->forward}, {"scan -> reconstruction", &level->backward}};
  for (const auto& [name, d] : directions) {
    if (d->samples == 0) continue;
    if (s.max_mean_error_m > 0 && d->mean_m > s.max_mean_error_m) {
      fail(absl::StrCat(at, name, " mean ", millimetres(d->mean_m), " (at most ",
                        millimetres(s.max_mean_error_m), ")"));
    }
    if (s.max_rms_error_m > 0 && d->rms_m > s.max_rms_error_m) {
      fail(absl::StrCat(at, name, " RMS ", millimetres(d->rms_m), " (at most ",
                        millimetres(s.max_rms_error_m), ")"));
    }
  }
  return v;
}

}  // namespace scanrig
