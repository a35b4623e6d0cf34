#include "fit/shape_model.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <unordered_map>

namespace scanrig {
namespace {

uint64_t edge_key(int32_t u, int32_t v) {
  const auto lo = static_cast<uint32_t>(std::min(u, v));
  const auto hi = static_cast<uint32_t>(std::max(u, v));
  return (static_cast<uint64_t>(lo) << 32) | hi;
}

// A frame is usable when its triangle is not a sliver: |e1 x e2| against the longer edge
// squared is sin(angle) scaled; below 1e-4 the 2x2 solve for (alpha, beta) is ill-conditioned.
constexpr double kMaxCoefficient = 4.0;

bool frame_ok(Vec3 p, Vec3 q, Vec3 r) {
  const Vec3 e1 = q - p, e2 = r - p;
  const double area2 = norm(cross(e1, e2));
  const double longest = std::max({squared_norm(e1), squared_norm(e2), squared_norm(r - q)});
  return longest > 0 && area2 > 1e-4 * longest;
}

// (alpha, beta, h) of v in frame (p, q, r); h normalised by sqrt(|e1 x e2|) (see header).
Vec3 frame_coordinates(Vec3 v, Vec3 p, Vec3 q, Vec3 r) {
  const Vec3 e1 = q - p, e2 = r - p;
  const Vec3 n = cross(e1, e2);
  const double len = norm(n);
  const Vec3 nh = n / len;
  const Vec3 d = v - p;
  const double height = dot(d, nh);
  const Vec3 w = d - height * nh;
  const double g11 = dot(e1, e1), g12 = dot(e1, e2), g22 = dot(e2, e2);
  const double det = g11 * g22 - g12 * g12;
  const double r1 = dot(w, e1), r2 = dot(w, e2);
  const double alpha = (g22 * r1 - g12 * r2) / det;
  const double beta = (g11 * r2 - g12 * r1) / det;
  return {alpha, beta, height / std::sqrt(len)};
}

}  // namespace

StatusOr<ShapeModel> ShapeModel::build(const TriangleMesh& rest) {
  const int32_t n = rest.vertex_count();
  if (rest.faces.empty()) {
    return absl::InvalidArgumentError("shape model: the mesh has no faces");
  }
  for (size_t f = 0; f < rest.faces.size(); ++f) {
    const Face& face = rest.faces[f];
    for (int k = 0; k < 3; ++k) {
      if (face[k] < 0 || face[k] >= n) {
        return absl::InvalidArgumentError("shape model: face " + std::to_string(f) +
                                          " has a vertex index out of range");
      }
    }
    if (face[0] == face[1] || face[1] == face[2] || face[0] == face[2]) {
      return absl::InvalidArgumentError("shape model: face " + std::to_string(f) +
                                        " repeats a vertex");
    }
    for (int k = 0; k < 3; ++k) {
      if (!is_finite(rest.positions[static_cast<size_t>(face[k])])) {
        return absl::InvalidArgumentError("shape model: face " + std::to_string(f) +
                                          " has a non-finite vertex");
      }
    }
  }

  // Edge -> up to two (face, opposite corner) entries; more on a non-manifold edge, where the
  // neighbour is ambiguous and the first other face is taken.
  struct EdgeFaces {
    int32_t face[2] = {-1, -1};
    int32_t opposite[2] = {-1, -1};
  };
  std::unordered_map<uint64_t, EdgeFaces> edges;
  edges.reserve(rest.faces.size() * 2);
  for (int32_t f = 0; f < rest.face_count(); ++f) {
    const Face& face = rest.faces[static_cast<size_t>(f)];
    for (int k = 0; k < 3; ++k) {
      EdgeFaces& e = edges[edge_key(face[k], face[(k + 1) % 3])];
      const int slot = e.face[0] < 0 ? 0 : 1;
      if (slot == 1 && e.face[1] >= 0) continue;
      e.face[slot] = f;
      e.opposite[slot] = face[(k + 2) % 3];
    }
  }
  // Vertex -> incident faces (CSR), for substitute frame vertices.
  std::vector<int32_t> start(static_cast<size_t>(n) + 1, 0);
  for (const Face& face : rest.faces)
    for (int32_t v : face) ++start[static_cast<size_t>(v) + 1];
  for (size_t i = 0; i < static_cast<size_t>(n); ++i) start[i + 1] += start[i];
  std::vector<int32_t> incident(static_cast<size_t>(start.back()));
  {
    std::vector<int32_t> fill(start.begin(), start.end() - 1);
    for (int32_t f = 0; f < rest.face_count(); ++f)
      for (int32_t v : rest.faces[static_cast<size_t>(f)])
        incident[static_cast<size_t>(fill[static_cast<size_t>(v)]++)] = f;
  }

  ShapeModel model;
  model.valence_.assign(static_cast<size_t>(n), 0);
  model.stats_.faces = rest.face_count();
  const auto& x = rest.positions;
  for (int32_t f = 0; f < rest.face_count(); ++f) {
    const Face& face = rest.faces[static_cast<size_t>(f)];
    FaceFrame frame;
    frame.corner = face;
    bool substituted = false;
    // Frame vertex k is the outer vertex across the edge opposite corner k.
    for (int k = 0; k < 3; ++k) {
      const int32_t u = face[(k + 1) % 3], v = face[(k + 2) % 3];
      const EdgeFaces& e = edges[edge_key(u, v)];
      int32_t outer = -1;
      for (int s = 0; s < 2; ++s) {
        if (e.face[s] >= 0 && e.face[s] != f) outer = e.opposite[s];
      }
      frame.frame[static_cast<size_t>(k)] = outer;
    }
    for (int k = 0; k < 3; ++k) {
      int32_t& slot = frame.frame[static_cast<size_t>(k)];
      const bool repeated =
          slot >= 0 && ((k > 0 && frame.frame[0] == slot) || (k > 1 && frame.frame[1] == slot));
      const bool on_face = slot == face[0] || slot == face[1] || slot == face[2];
      if (slot >= 0 && !repeated && !on_face) continue;
      // Substitute: the 1-ring neighbour of the edge's end points closest to the mirror of the
      // opposite corner across the edge, i.e. where the missing outer vertex would have been.
      const int32_t w = face[static_cast<size_t>(k)];
      const int32_t u = face[(k + 1) % 3], v = face[(k + 2) % 3];
      const Vec3 mirror =
          x[static_cast<size_t>(u)] + x[static_cast<size_t>(v)] - x[static_cast<size_t>(w)];
      int32_t best = -1;
      double best_d = std::numeric_limits<double>::infinity();
      for (int32_t end : {u, v}) {
        for (int32_t i = start[static_cast<size_t>(end)]; i < start[static_cast<size_t>(end) + 1];
             ++i) {
          for (int32_t c : rest.faces[static_cast<size_t>(incident[static_cast<size_t>(i)])]) {
            if (c == face[0] || c == face[1] || c == face[2]) continue;
            bool used = false;
            for (int o = 0; o < 3; ++o)
              if (o != k && frame.frame[static_cast<size_t>(o)] == c) used = true;
            if (used) continue;
            const double d = squared_norm(x[static_cast<size_t>(c)] - mirror);
            if (d < best_d) {
              best_d = d;
              best = c;
            }
          }
        }
      }
      slot = best;
      substituted = true;
    }
    const bool complete = frame.frame[0] >= 0 && frame.frame[1] >= 0 && frame.frame[2] >= 0;
    if (!complete ||
        !frame_ok(x[static_cast<size_t>(frame.frame[0])], x[static_cast<size_t>(frame.frame[1])],
                  x[static_cast<size_t>(frame.frame[2])])) {
      ++model.stats_.faces_without_frame;
      continue;
    }
    if (substituted) ++model.stats_.faces_with_substitute_frame;
    const Vec3 p = x[static_cast<size_t>(frame.frame[0])];
    const Vec3 q = x[static_cast<size_t>(frame.frame[1])];
    const Vec3 r = x[static_cast<size_t>(frame.frame[2])];
    double largest = 0;
    for (int k = 0; k < 3; ++k) {
      const Vec3 c = frame_coordinates(x[static_cast<size_t>(face[k])], p, q, r);
      frame.coords[static_cast<size_t>(k)] = c;
      largest = std::max({largest, std::abs(c.x), std::abs(c.y), std::abs(c.z)});
    }
    // A corner far outside its frame (|coefficient| > kMaxCoefficient: a skewed substitute at a
    // boundary, a sliver neighbour) amplifies its frame's errors in every prediction and makes
    // the explicit iteration unstable; such a face is left unconstrained.
    if (largest > kMaxCoefficient) {
      ++model.stats_.faces_without_frame;
      continue;
    }
    model.stats_.max_coefficient = std::max(model.stats_.max_coefficient, largest);
    for (int k = 0; k < 3; ++k) ++model.valence_[static_cast<size_t>(face[k])];
    model.frames_.push_back(frame);
  }
  for (int32_t v : model.valence_)
    if (v == 0) ++model.stats_.vertices_unconstrained;
  return model;
}

template <typename Visit>
void ShapeModel::for_each_prediction(std::span<const Vec3> x, Visit&& visit) const {
  for (const FaceFrame& fr : frames_) {
    const Vec3 p = x[static_cast<size_t>(fr.frame[0])];
    const Vec3 e1 = x[static_cast<size_t>(fr.frame[1])] - p;
    const Vec3 e2 = x[static_cast<size_t>(fr.frame[2])] - p;
    const Vec3 n = cross(e1, e2);
    const double len = norm(n);
    for (int k = 0; k < 3; ++k) {
      const int32_t i = fr.corner[static_cast<size_t>(k)];
      if (!(len > 1e-300)) {
        // The frame collapsed during the fit: this face predicts nothing this step.
        visit(i, x[static_cast<size_t>(i)]);
        continue;
      }
      const Vec3 c = fr.coords[static_cast<size_t>(k)];
      visit(i, p + c.x * e1 + c.y * e2 + (c.z / std::sqrt(len)) * n);
    }
  }
}

void ShapeModel::mean_prediction(std::span<const Vec3> x, std::span<Vec3> target) const {
  std::fill(target.begin(), target.end(), Vec3{});
  for_each_prediction(x, [&](int32_t i, Vec3 pred) { target[static_cast<size_t>(i)] += pred; });
  for (size_t i = 0; i < target.size(); ++i) {
    target[i] = valence_[i] > 0 ? target[i] / valence_[i] : x[i];
  }
}

double ShapeModel::energy(std::span<const Vec3> x) const {
  double e = 0;
  for_each_prediction(x, [&](int32_t i, Vec3 pred) {
    e += squared_norm(x[static_cast<size_t>(i)] - pred) / valence_[static_cast<size_t>(i)];
  });
  return e;
}

}  // namespace scanrig
