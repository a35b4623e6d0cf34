#include "metrics/closest_point_index.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "mesh/validate.h"

namespace scanrig {
namespace {

struct TriangleClosest {
  Vec3 point;
  Vec3 barycentric;
  double squared_distance;
};

// Ericson, "Real-Time Collision Detection" 5.1.5: Voronoi-region tests, no square roots.
// Degenerate triangles fall through to an edge or vertex region, so the result stays finite.
// mesh/triangle_geometry.h has the same algorithm (with feature classification); this copy
// exists so that the compiler can inline it into the Embree callbacks, the innermost loop of
// the evaluation (~10 calls per query), which a call into another translation unit prevents.
// Always inlined: it is the innermost loop of every query (see above).
[[gnu::always_inline]] inline TriangleClosest closest_on_triangle(Vec3 p, Vec3 a, Vec3 b, Vec3 c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  auto make = [&](double u, double v, double w) {
    const Vec3 q = u * a + v * b + w * c;
    return TriangleClosest{q, {u, v, w}, squared_norm(p - q)};
  };
  if (d1 <= 0 && d2 <= 0) return make(1, 0, 0);
  const Vec3 bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return make(0, 1, 0);
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return make(1 - v, v, 0);
  }
  const Vec3 cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return make(0, 0, 1);
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return make(1 - w, 0, w);
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return make(0, 1 - w, w);
  }
  const double sum = va + vb + vc;
  if (!(sum > 0)) {
    // Zero area but no vertex/edge region claimed the point (can only happen through
    // rounding): take the best of the three edges.
    TriangleClosest best{a, {1, 0, 0}, squared_norm(p - a)};
    const Vec3 corners[3] = {a, b, c};
    for (int e = 0; e < 3; ++e) {
      const Vec3 s = corners[e], t = corners[(e + 1) % 3];
      const double len2 = squared_norm(t - s);
      const double u = len2 > 0 ? std::clamp(dot(p - s, t - s) / len2, 0.0, 1.0) : 0.0;
      const Vec3 q = s + u * (t - s);
      if (squared_norm(p - q) < best.squared_distance) {
        Vec3 bary{0, 0, 0};
        bary[e] = 1 - u;
        bary[(e + 1) % 3] = u;
        best = {q, bary, squared_norm(p - q)};
      }
    }
    return best;
  }
  const double denom = 1.0 / sum;
  const double v = vb * denom, w = vc * denom;
  return make(1 - v - w, v, w);
}

struct ClosestPointIndexData {
  // Each face's corners side by side (72 bytes): one or two cache lines per triangle test
  // instead of an index lookup and three scattered vertex reads.
  std::vector<std::array<Vec3, 3>> corners;
  // Bounding sphere per face (centroid, radius): a cheap rejection in the gather callback,
  // which Embree calls for every triangle of a leaf whose box meets the query sphere.
  std::vector<std::array<double, 4>> spheres;
};

struct QueryState {
  const ClosestPointIndexData* data;
  Vec3 p;
  SurfaceHit hit;
  double best_squared;
};

bool query_callback(RTCPointQueryFunctionArguments* args) {
  auto* state = static_cast<QueryState*>(args->userPtr);
  const auto& t = state->data->corners[args->primID];
  const TriangleClosest c = closest_on_triangle(state->p, t[0], t[1], t[2]);
  if (c.squared_distance < state->best_squared) {
    state->best_squared = c.squared_distance;
    state->hit.face = static_cast<int32_t>(args->primID);
    state->hit.point = c.point;
    state->hit.barycentric = c.barycentric;
    // Embree prunes in float: pad the radius by a relative ulp-scale margin so a box that
    // float rounding puts just outside is still visited.
    const double r = std::sqrt(c.squared_distance);
    args->query->radius = static_cast<float>(r * (1 + 1e-6) + 1e-9);
    return true;
  }
  return false;
}

struct GatherState {
  const ClosestPointIndexData* data;
  Vec3 center;
  double radius;
  double radius_sq;
  size_t limit;
  bool overflow;
  std::vector<std::pair<double, int32_t>>* out;
};

bool gather_callback(RTCPointQueryFunctionArguments* args) {
  auto* state = static_cast<GatherState*>(args->userPtr);
  if (state->overflow) return false;
  const auto& sphere = state->data->spheres[args->primID];
  const double dx = state->center.x - sphere[0], dy = state->center.y - sphere[1],
               dz = state->center.z - sphere[2];
  const double reach = state->radius + sphere[3];
  if (dx * dx + dy * dy + dz * dz > reach * reach) return false;
  const auto& t = state->data->corners[args->primID];
  const TriangleClosest c = closest_on_triangle(state->center, t[0], t[1], t[2]);
  if (c.squared_distance > state->radius_sq) return false;
  if (state->out->size() >= state->limit) {
    state->overflow = true;
    args->query->radius = 0;  // ends the traversal early
    return true;
  }
  state->out->emplace_back(std::sqrt(c.squared_distance), static_cast<int32_t>(args->primID));
  return false;
}

}  // namespace

struct ClosestPointIndex::Impl {
  ClosestPointIndexData data;
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

ClosestPointIndex::ClosestPointIndex(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ClosestPointIndex::ClosestPointIndex(ClosestPointIndex&&) noexcept = default;
ClosestPointIndex& ClosestPointIndex::operator=(ClosestPointIndex&&) noexcept = default;
ClosestPointIndex::~ClosestPointIndex() = default;

int32_t ClosestPointIndex::face_count() const {
  return static_cast<int32_t>(impl_->data.corners.size());
}

StatusOr<ClosestPointIndex> ClosestPointIndex::build(const TriangleMesh& mesh) {
  SCANRIG_RETURN_IF_ERROR(annotate(validate_mesh(mesh), "closest-point index"));
  auto impl = std::make_unique<Impl>();
  impl->data.corners.resize(mesh.faces.size());
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    for (int k = 0; k < 3; ++k) impl->data.corners[f][k] = mesh.positions[mesh.faces[f][k]];
  }
  impl->data.spheres.resize(mesh.faces.size());
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    const auto& t = impl->data.corners[f];
    const Vec3 c = (t[0] + t[1] + t[2]) / 3.0;
    const double r = std::sqrt(
        std::max({squared_norm(t[0] - c), squared_norm(t[1] - c), squared_norm(t[2] - c)}));
    impl->data.spheres[f] = {c.x, c.y, c.z, r * (1 + 1e-9)};
  }
  impl->device = rtcNewDevice(nullptr);
  if (!impl->device) {
    return absl::InternalError("closest-point index: Embree device creation failed (error " +
                               std::to_string(rtcGetDeviceError(nullptr)) + ")");
  }
  impl->scene = rtcNewScene(impl->device);
  rtcSetSceneBuildQuality(impl->scene, RTC_BUILD_QUALITY_MEDIUM);
  RTCGeometry geom = rtcNewGeometry(impl->device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0,
                                                         RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                         mesh.positions.size()));
  auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), mesh.faces.size()));
  if (!vb || !ib) {
    rtcReleaseGeometry(geom);
    return absl::ResourceExhaustedError("closest-point index: Embree could not allocate buffers");
  }
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    vb[3 * i] = static_cast<float>(mesh.positions[i].x);
    vb[3 * i + 1] = static_cast<float>(mesh.positions[i].y);
    vb[3 * i + 2] = static_cast<float>(mesh.positions[i].z);
  }
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    for (int k = 0; k < 3; ++k) ib[3 * f + k] = static_cast<unsigned>(mesh.faces[f][k]);
  }
  rtcCommitGeometry(geom);
  rtcAttachGeometry(impl->scene, geom);
  rtcReleaseGeometry(geom);
  rtcCommitScene(impl->scene);
  if (const RTCError err = rtcGetDeviceError(impl->device); err != RTC_ERROR_NONE) {
    return absl::InternalError("closest-point index: Embree scene build failed (error " +
                               std::to_string(static_cast<int>(err)) + ")");
  }
  return ClosestPointIndex(std::move(impl));
}

bool ClosestPointIndex::faces_within(Vec3 center, double radius_m, size_t limit,
                                     std::vector<std::pair<double, int32_t>>* out) const {
  out->clear();
  GatherState state{&impl_->data, center, radius_m, radius_m * radius_m, limit, false, out};
  RTCPointQuery query;
  query.x = static_cast<float>(center.x);
  query.y = static_cast<float>(center.y);
  query.z = static_cast<float>(center.z);
  query.time = 0;
  query.radius = static_cast<float>(radius_m * (1 + 1e-6) + 1e-9);
  RTCPointQueryContext context;
  rtcInitPointQueryContext(&context);
  rtcPointQuery(impl_->scene, &query, &context, gather_callback, &state);
  // Insertion sort: the lists are short (at most `limit`), where it beats std::sort.
  for (size_t i = 1; i < out->size(); ++i) {
    const auto item = (*out)[i];
    size_t j = i;
    for (; j > 0 && (*out)[j - 1].first > item.first; --j) (*out)[j] = (*out)[j - 1];
    (*out)[j] = item;
  }
  return !state.overflow;
}

SurfaceHit ClosestPointIndex::closest_among(
    Vec3 p, Vec3 center, const std::vector<std::pair<double, int32_t>>& candidates) const {
  const double delta = norm(p - center);
  double best_sq = std::numeric_limits<double>::infinity();
  SurfaceHit hit;
  for (const auto& [dc, face] : candidates) {
    if (dc - delta >= hit.distance_m) break;  // sorted by dc: no later face can be closer
    const auto& t = impl_->data.corners[face];
    const TriangleClosest c = closest_on_triangle(p, t[0], t[1], t[2]);
    if (c.squared_distance < best_sq) {
      best_sq = c.squared_distance;
      hit = {face, c.point, c.barycentric, std::sqrt(c.squared_distance)};
    }
  }
  return hit;
}

double ClosestPointIndex::squared_distance_to_face(int32_t face, Vec3 p, Vec3* barycentric) const {
  const auto& t = impl_->data.corners[face];
  const TriangleClosest c = closest_on_triangle(p, t[0], t[1], t[2]);
  if (barycentric) *barycentric = c.barycentric;
  return c.squared_distance;
}

SurfaceHit ClosestPointIndex::closest(Vec3 p, double max_distance_m, int32_t hint_face) const {
  QueryState state{&impl_->data, p, {}, max_distance_m * max_distance_m};
  const auto& corners = impl_->data.corners;
  if (hint_face >= 0 && hint_face < static_cast<int32_t>(corners.size())) {
    const auto& t = corners[hint_face];
    const TriangleClosest c = closest_on_triangle(p, t[0], t[1], t[2]);
    if (c.squared_distance <= state.best_squared) {
      state.best_squared = c.squared_distance;
      state.hit = {hint_face, c.point, c.barycentric, 0};
    }
  }
  RTCPointQuery query;
  query.x = static_cast<float>(p.x);
  query.y = static_cast<float>(p.y);
  query.z = static_cast<float>(p.z);
  query.time = 0;
  const double r = std::sqrt(state.best_squared);
  query.radius = std::isfinite(r) ? static_cast<float>(r * (1 + 1e-6) + 1e-9)
                                  : std::numeric_limits<float>::infinity();
  RTCPointQueryContext context;
  rtcInitPointQueryContext(&context);
  rtcPointQuery(impl_->scene, &query, &context, query_callback, &state);
  if (state.hit.face >= 0) state.hit.distance_m = std::sqrt(state.best_squared);
  return state.hit;
}

}  // namespace scanrig
