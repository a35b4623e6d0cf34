#pragma once
// An order statistic by rank, for colour-ramp ends and robust sizes that a few extreme values
// must not stretch.
#include <algorithm>
#include <cstddef>
#include <vector>

namespace scanrig {

/// The value below which `fraction` ([0, 1], clamped) of `values` lie, by rank (the element at
/// index floor(fraction * (n - 1)) of the sorted values); 0 for no values.
inline double percentile(std::vector<double> values, double fraction) {
  if (values.empty()) return 0;
  const auto k = static_cast<std::ptrdiff_t>(std::clamp(fraction, 0.0, 1.0) * (values.size() - 1));
  std::nth_element(values.begin(), values.begin() + k, values.end());
  return values[k];
}

}  // namespace scanrig
