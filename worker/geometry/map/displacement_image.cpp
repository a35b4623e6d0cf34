#include "map/displacement_image.h"

#include <algorithm>
#include <cmath>

namespace scanrig {

BilinearTaps bilinear_taps(int width, int height, Vec2 uv) {
  const Vec2 t = uv_to_texel(width, height, uv);
  const double x = std::clamp(t.x, 0.0, static_cast<double>(width - 1));
  const double y = std::clamp(t.y, 0.0, static_cast<double>(height - 1));
  BilinearTaps taps;
  taps.x0 = std::min(static_cast<int>(x), width - 1);
  taps.y0 = std::min(static_cast<int>(y), height - 1);
  taps.x1 = std::min(taps.x0 + 1, width - 1);
  taps.y1 = std::min(taps.y0 + 1, height - 1);
  taps.fx = x - taps.x0;
  taps.fy = y - taps.y0;
  return taps;
}

double sample_bilinear(const DisplacementImage& image, Vec2 uv) {
  if (image.empty()) return 0;
  const BilinearTaps t = bilinear_taps(image.width, image.height, uv);
  const double top = (1 - t.fx) * image.at(t.x0, t.y0) + t.fx * image.at(t.x1, t.y0);
  const double bottom = (1 - t.fx) * image.at(t.x0, t.y1) + t.fx * image.at(t.x1, t.y1);
  return (1 - t.fy) * top + t.fy * bottom;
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
