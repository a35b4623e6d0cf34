#include "animate/export_fixtures.h"

#include <gtest/gtest.h>

#include <cmath>

#include "animate/test_pelt.h"
#include "model/mannequin.h"

namespace scanrig::testing {

Template mannequin_with_chart() {
  // Flattening the pelt takes seconds: once per test process.
  static const Template charted = [] {
    Template t = make_mannequin();
    if (!t.mesh.has_uvs()) {
      const Status s = add_humanoid_pelt(&t.mesh);
      EXPECT_TRUE(s.ok()) << s;
    }
    return t;
  }();
  return charted;
}

DisplacementImage ripple_map(int size) {
  DisplacementImage im;
  im.width = im.height = size;
  im.d_m.resize(size_t(size) * size);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      im.at(x, y) = float(0.004 * std::sin(0.2 * x) * std::cos(0.15 * y) - 0.001);
    }
  return im;
}

}  // namespace scanrig::testing
