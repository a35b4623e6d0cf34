#pragma once
// Helpers shared by the synth module's files (synth.cpp, garment.cpp); not part of its API.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>

#include "core/vec.h"
#include "mesh/triangle_mesh.h"

namespace scanrig::synth_internal {

inline constexpr double kPi = 3.14159265358979323846;

// Random numbers.
// std::mt19937_64 is specified bit for bit by the standard; the distributions are not, so the
// uniform and normal draws are written out here for output that is the same on every platform.
inline uint64_t splitmix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

class Rng {
 public:
  // One independent stream per stage: changing, say, the noise does not change the pose.
  Rng(uint64_t seed, uint64_t stream) : engine_(splitmix64(seed ^ splitmix64(stream))) {}
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }  // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  double normal() {
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
  }
  Vec3 unit_vector() {
    const double z = uniform(-1, 1), a = uniform(0, 2 * kPi);
    const double r = std::sqrt(std::max(0.0, 1 - z * z));
    return {r * std::cos(a), r * std::sin(a), z};
  }
  uint64_t index(uint64_t n) { return n == 0 ? 0 : engine_() % n; }

 private:
  std::mt19937_64 engine_;
};

enum Stream : uint64_t {
  kPoseStream = 1,
  kShapeStream,
  kDetailStream,
  kNoiseStream,
  kHoleStream,
  kOutlierStream,
  kLandmarkStream,
  kGarmentStream,  // appended: the streams above keep their values, plain subjects their bytes
};

inline int dominant_bone(const SkinInfluences& s) {
  int best = 0;
  for (int k = 1; k < SkinInfluences::kMaxInfluences; ++k) {
    if (s.weight[k] > s.weight[best]) best = k;
  }
  return s.bone[best];
}

inline double bone_weight(const SkinInfluences& s, int bone) {
  double w = 0;
  for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
    if (s.bone[k] == bone) w += s.weight[k];
  }
  return w;
}

}  // namespace scanrig::synth_internal
