#include "fit/fold_guard.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <unordered_map>
#include <utility>

namespace scanrig::fit_detail {

FoldGuard::FoldGuard(const std::vector<Face>& faces, const std::vector<Vec3>& x0,
                     double min_angle_fraction, double reference_min_angle)
    : faces_(faces) {
  const size_t nf = faces.size();
  neighbours_.assign(nf, {-1, -1, -1});
  std::unordered_map<uint64_t, std::pair<int32_t, int>> open;
  open.reserve(2 * nf);
  for (size_t f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const auto u = static_cast<uint32_t>(faces[f][static_cast<size_t>(k)]);
      const auto v = static_cast<uint32_t>(faces[f][static_cast<size_t>((k + 1) % 3)]);
      const uint64_t key = (static_cast<uint64_t>(std::min(u, v)) << 32) | std::max(u, v);
      auto [it, fresh] = open.try_emplace(key, static_cast<int32_t>(f), k);
      if (!fresh && it->second.first >= 0) {
        const auto g = static_cast<size_t>(it->second.first);
        neighbours_[f][static_cast<size_t>(k)] = static_cast<int32_t>(g);
        neighbours_[g][static_cast<size_t>(it->second.second)] = static_cast<int32_t>(f);
        it->second.first = -1;  // a third face on the edge: non-manifold, left unpaired
      }
    }
  double min_angle = std::numbers::pi;
  normals_.resize(nf);
  std::vector<double> angle0(nf);
  for (size_t f = 0; f < nf; ++f) {
    normals_[f] = scaled_normal(x0, f);
    angle0[f] = smallest_angle(x0, f);
    min_angle = std::min(min_angle, angle0[f]);
  }
  if (reference_min_angle > 0) min_angle = reference_min_angle;
  // Never below MeshQuality's degenerate threshold of 0.1 degree (with a margin). A face that
  // starts below the floor (the registration sheared it) may not get any worse.
  const double floor = std::max(min_angle_fraction * min_angle, 0.12 * std::numbers::pi / 180);
  cos_floor_.resize(nf);
  for (size_t f = 0; f < nf; ++f) cos_floor_[f] = std::cos(std::min(floor, angle0[f]));
  exempt_.resize(nf);
  for (size_t f = 0; f < nf; ++f) exempt_[f] = bad(x0, f);
}

int FoldGuard::repair(const std::vector<Vec3>& x_old, std::vector<Vec3>& x) {
  const size_t nf = faces_.size();
  for (size_t f = 0; f < nf; ++f) normals_[f] = scaled_normal(x, f);
  std::vector<size_t> bad_faces;
  for (size_t f = 0; f < nf; ++f)
    if (!exempt_[f] && bad(x, f)) bad_faces.push_back(f);
  if (bad_faces.empty()) return 0;
  held_.assign(x.size(), 0);
  int held = 0;
  for (int pass = 0; !bad_faces.empty(); ++pass) {
    touched_.clear();
    for (size_t f : bad_faces) {
      close_over(f);
      for (int32_t g : neighbours_[f])
        if (g >= 0) close_over(static_cast<size_t>(g));
    }
    for (int32_t v : touched_) {
      const auto i = static_cast<size_t>(v);
      if (held_[i] == 0) ++held;
      held_[i] = 2;
      x[i] = pass < kShrinkPasses ? x_old[i] + 0.5 * (x[i] - x_old[i]) : x_old[i];
    }
    // Re-examine the faces around the moved vertices (and their neighbours).
    std::vector<size_t> check;
    for (int32_t v : touched_) held_[static_cast<size_t>(v)] = 1;
    for (size_t f = 0; f < nf; ++f) {
      const Face& fc = faces_[f];
      if (held_[static_cast<size_t>(fc[0])] == 1 || held_[static_cast<size_t>(fc[1])] == 1 ||
          held_[static_cast<size_t>(fc[2])] == 1)
        normals_[f] = scaled_normal(x, f);
    }
    bad_faces.clear();
    for (size_t f = 0; f < nf; ++f)
      if (!exempt_[f] && near_touched(f) && bad(x, f)) bad_faces.push_back(f);
    for (int32_t v : touched_) held_[static_cast<size_t>(v)] = 2;
    if (pass > static_cast<int>(x.size()) + kShrinkPasses) break;  // cannot happen; a bound
  }
  return held;
}

Vec3 FoldGuard::scaled_normal(const std::vector<Vec3>& x, size_t f) const {
  const Face& t = faces_[f];
  const Vec3 a = x[static_cast<size_t>(t[0])];
  return cross(x[static_cast<size_t>(t[1])] - a, x[static_cast<size_t>(t[2])] - a);
}

double FoldGuard::smallest_angle(const std::vector<Vec3>& x, size_t f) const {
  const Face& t = faces_[f];
  double m = std::numbers::pi;
  for (int k = 0; k < 3; ++k) {
    const Vec3 p = x[static_cast<size_t>(t[static_cast<size_t>(k)])];
    const Vec3 e1 = x[static_cast<size_t>(t[static_cast<size_t>((k + 1) % 3)])] - p;
    const Vec3 e2 = x[static_cast<size_t>(t[static_cast<size_t>((k + 2) % 3)])] - p;
    if (!(squared_norm(e1) > 0 && squared_norm(e2) > 0)) return 0;
    m = std::min(m, std::atan2(norm(cross(e1, e2)), dot(e1, e2)));
  }
  return m;
}

bool FoldGuard::bad(const std::vector<Vec3>& x, size_t f) const {
  const Vec3 n = normals_[f];
  if (!(0.5 * norm(n) >= 1e-12)) return true;
  Vec3 around{};
  for (int32_t g : neighbours_[f])
    if (g >= 0) around += normals_[static_cast<size_t>(g)];
  if (dot(n, around) < 0) return true;
  return has_angle_below(x, f, cos_floor_[f]);
}

bool FoldGuard::has_angle_below(const std::vector<Vec3>& x, size_t f, double cos_floor) const {
  const Face& t = faces_[f];
  for (int k = 0; k < 3; ++k) {
    const Vec3 p = x[static_cast<size_t>(t[static_cast<size_t>(k)])];
    const Vec3 e1 = x[static_cast<size_t>(t[static_cast<size_t>((k + 1) % 3)])] - p;
    const Vec3 e2 = x[static_cast<size_t>(t[static_cast<size_t>((k + 2) % 3)])] - p;
    const double l1 = squared_norm(e1), l2 = squared_norm(e2);
    if (!(l1 > 0 && l2 > 0)) return true;
    const double d = dot(e1, e2);
    if (d > 0 && d * d > cos_floor * cos_floor * l1 * l2) return true;
  }
  return false;
}

void FoldGuard::close_over(size_t f) {
  for (int32_t v : faces_[f]) touched_.push_back(v);
}

bool FoldGuard::near_touched(size_t f) const {
  auto hit = [&](size_t g) {
    const Face& t = faces_[g];
    return held_[static_cast<size_t>(t[0])] == 1 || held_[static_cast<size_t>(t[1])] == 1 ||
           held_[static_cast<size_t>(t[2])] == 1;
  };
  if (hit(f)) return true;
  for (int32_t g : neighbours_[f])
    if (g >= 0 && hit(static_cast<size_t>(g))) return true;
  return false;
}

}  // namespace scanrig::fit_detail
