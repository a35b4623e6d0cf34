#pragma once
// The displacement image: one scalar d (metres, along the interpolated control normal) per
// texel of the control mesh's UV chart (paper section 5, Fig. 9-10; docs/pipeline.md, "map").
//
// Texel convention: texel (x, y) -- column x, row y, row 0 at the top of the image -- has its
// centre at u = (x + 0.5) / width, v = 1 - (y + 0.5) / height (v up, as OBJ and the chart).
// Files store 16 bits: d = offset_m + q * scale_m for q in [0, 65535] (map/image_io.h).
#include <cstdint>
#include <vector>

#include "core/vec.h"

namespace scanrig {

struct DisplacementImage {
  int width = 0, height = 0;
  std::vector<float> d_m;  ///< row-major, width * height
  /// 16-bit quantisation over [d_min, d_max]: d = offset_m + q * scale_m.
  double offset_m = 0;
  double scale_m = 0;
  /// The largest error quantisation introduces (scale_m / 2): the paper's e (Tables 1-2).
  double quantisation_error_m = 0;

  bool empty() const { return width <= 0 || height <= 0; }
  float at(int x, int y) const { return d_m[static_cast<size_t>(y) * width + x]; }
  float& at(int x, int y) { return d_m[static_cast<size_t>(y) * width + x]; }
};

/// Bilinear sample at chart position uv (clamped to the image).
double sample_bilinear(const DisplacementImage& image, Vec2 uv);

/// uv -> continuous texel coordinates in which texel (x, y)'s centre is (x, y).
inline Vec2 uv_to_texel(int width, int height, Vec2 uv) {
  return {uv.x * width - 0.5, (1.0 - uv.y) * height - 0.5};
}
inline Vec2 uv_to_texel(const DisplacementImage& image, Vec2 uv) {
  return uv_to_texel(image.width, image.height, uv);
}

/// The four texels a bilinear sample at uv reads and its weights: (x0, y0) (1 - fx)(1 - fy),
/// (x1, y0) fx (1 - fy), (x0, y1) (1 - fx) fy, (x1, y1) fx fy; clamped to a width x height
/// image (which must not be empty). Shared by every per-texel image of the chart.
struct BilinearTaps {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  double fx = 0, fy = 0;
};
BilinearTaps bilinear_taps(int width, int height, Vec2 uv);

/// Sets offset_m/scale_m/quantisation_error_m from the image's range, and returns the
/// 16-bit codes (row-major). A constant image gets scale_m = 0 and all codes 0.
std::vector<uint16_t> quantise(DisplacementImage& image);

/// The inverse of quantise: d_m from codes, offset_m and scale_m (which must be set).
void dequantise(DisplacementImage& image, const std::vector<uint16_t>& codes);

}  // namespace scanrig
