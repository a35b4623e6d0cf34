#include "map/displacement_image.h"

#include <algorithm>
#include <cmath>

namespace scanrig {

double sample_bilinear(const DisplacementImage& image, Vec2 uv) {
  if (image.empty()) return 0;
  const Vec2 t = uv_to_texel(image, uv);
  const double x = std::clamp(t.x, 0.0, static_cast<double>(image.width - 1));
  const double y = std::clamp(t.y, 0.0, static_cast<double>(image.height - 1));
  const int x0 = std::min(static_cast<int>(x), image.width - 1);
  const int y0 = std::min(static_cast<int>(y), image.height - 1);
  const int x1 = std::min(x0 + 1, image.width - 1), y1 = std::min(y0 + 1, image.height - 1);
  const double fx = x - x0, fy = y - y0;
  const double top = (1 - fx) * image.at(x0, y0) + fx * image.at(x1, y0);
  const double bottom = (1 - fx) * image.at(x0, y1) + fx * image.at(x1, y1);
  return (1 - fy) * top + fy * bottom;
}

std::vector<uint16_t> quantise(DisplacementImage& image) {
  std::vector<uint16_t> codes(image.d_m.size(), 0);
  if (image.d_m.empty()) return codes;
  const auto [lo, hi] = std::minmax_element(image.d_m.begin(), image.d_m.end());
  image.offset_m = *lo;
  image.scale_m = (static_cast<double>(*hi) - *lo) / 65535.0;
  image.quantisation_error_m = 0.5 * image.scale_m;
  if (image.scale_m <= 0) return codes;
  for (size_t i = 0; i < codes.size(); ++i) {
    const double q = std::round((image.d_m[i] - image.offset_m) / image.scale_m);
    codes[i] = static_cast<uint16_t>(std::clamp(q, 0.0, 65535.0));
  }
  return codes;
}

void dequantise(DisplacementImage& image, const std::vector<uint16_t>& codes) {
  image.d_m.resize(codes.size());
  for (size_t i = 0; i < codes.size(); ++i) {
    image.d_m[i] = static_cast<float>(image.offset_m + codes[i] * image.scale_m);
  }
}

}  // namespace scanrig
