#pragma once
// Shared by the synth tests: the mannequin, made once, and a small subject's settings.
#include <cstdint>

#include "model/mannequin.h"
#include "synth/synth.h"

namespace scanrig::testing {

inline const Template& mannequin() {
  static const Template t = make_mannequin();
  return t;
}

/// A 20k-triangle subject: a few hundred milliseconds to make.
inline SynthSettings small(uint64_t seed) {
  SynthSettings s;
  s.seed = seed;
  s.target_triangles = 20'000;
  return s;
}

}  // namespace scanrig::testing
