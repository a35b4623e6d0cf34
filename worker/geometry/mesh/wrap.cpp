// The scan's wrap: a closing of its solid, polygonised and remeshed (mesh/wrap.h).
#include "mesh/wrap.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/stopwatch.h"
#include "mesh/isotropic_remesh.h"
#include "mesh/normals.h"
#include "mesh/polygonise.h"
#include "mesh/topology.h"
#include "mesh/triangle_geometry.h"

namespace scanrig {
namespace {

Vec3 min3(Vec3 a, Vec3 b) { return {std::min(a.x, b.x), std::min(a.y, b.y), std::min(a.z, b.z)}; }
Vec3 max3(Vec3 a, Vec3 b) { return {std::max(a.x, b.x), std::max(a.y, b.y), std::max(a.z, b.z)}; }

constexpr float kFar = 1e20f;

// Felzenszwalb & Huttenlocher (2012): the squared distance transform of a sampled function
// along one line, f -> min_q (p - q)^2 + f(q), in O(n) (the lower envelope of parabolas; an
// empty sample is a parabola kFar high, which never wins where a real one reaches). `arg`
// receives, per sample, the winning sample's index.
void distance_transform_1d(const double* f, int n, double* out, int* arg, std::vector<int>& v,
                           std::vector<double>& z) {
  v.assign(n, 0);
  z.assign(n + 1, 0.0);
  const double inf = std::numeric_limits<double>::infinity();
  int k = 0;
  z[0] = -inf;
  z[1] = inf;
  const auto meet = [&](int q, int p) {
    return ((f[q] + double(q) * q) - (f[p] + double(p) * p)) / (2.0 * (q - p));
  };
  for (int q = 1; q < n; ++q) {
    double s = meet(q, v[k]);
    while (s <= z[k]) {
      --k;
      s = meet(q, v[k]);
    }
    ++k;
    v[k] = q;
    z[k] = s;
    z[k + 1] = inf;
  }
  k = 0;
  for (int q = 0; q < n; ++q) {
    while (z[k + 1] < q) ++k;
    const double d = q - v[k];
    out[q] = d * d + f[v[k]];
    arg[q] = v[k];
  }
}

// The feature transform of a set of grid nodes: for every node, the nearest node of the set
// (-1 when the set is empty), by three passes of the 1-D transform that carry the winners.
std::vector<int64_t> nearest_node(const std::vector<uint8_t>& in_set, int nx, int ny, int nz) {
  const int64_t total = static_cast<int64_t>(nx) * ny * nz;
  std::vector<float> f(total);
  std::vector<int64_t> feature(total, -1);
  for (int64_t id = 0; id < total; ++id) {
    f[id] = in_set[id] ? 0.0f : kFar;
    if (in_set[id]) feature[id] = id;
  }
  std::vector<double> line, out, z;
  std::vector<int> v, arg;
  std::vector<int64_t> carried;
  const auto pass = [&](int n, int64_t stride, auto starts) {
    line.resize(n);
    out.resize(n);
    arg.resize(n);
    carried.resize(n);
    starts([&](int64_t base) {
      for (int i = 0; i < n; ++i) {
        line[i] = f[base + i * stride];
        carried[i] = feature[base + i * stride];
      }
      distance_transform_1d(line.data(), n, out.data(), arg.data(), v, z);
      for (int i = 0; i < n; ++i) {
        f[base + i * stride] = static_cast<float>(std::min(out[i], double{kFar}));
        feature[base + i * stride] = carried[arg[i]];
      }
    });
  };
  const int64_t sx = 1, sy = nx, sz = static_cast<int64_t>(nx) * ny;
  pass(nx, sx, [&](auto fn) {
    for (int k = 0; k < nz; ++k)
      for (int j = 0; j < ny; ++j) fn(k * sz + j * sy);
  });
  pass(ny, sy, [&](auto fn) {
    for (int k = 0; k < nz; ++k)
      for (int i = 0; i < nx; ++i) fn(k * sz + i);
  });
  pass(nz, sz, [&](auto fn) {
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) fn(j * sy + i);
  });
  return feature;
}

// The trilinear interpolant of the grid and its gradient (central differences of it).
class GridField {
 public:
  explicit GridField(const ScalarGrid& g) : g_(g) {}

  double value(Vec3 p) const {
    const Vec3 q = (p - g_.origin) / g_.spacing_m;
    const int i = std::clamp(static_cast<int>(std::floor(q.x)), 0, g_.nx - 2);
    const int j = std::clamp(static_cast<int>(std::floor(q.y)), 0, g_.ny - 2);
    const int k = std::clamp(static_cast<int>(std::floor(q.z)), 0, g_.nz - 2);
    const double u = std::clamp(q.x - i, 0.0, 1.0), v = std::clamp(q.y - j, 0.0, 1.0),
                 w = std::clamp(q.z - k, 0.0, 1.0);
    const auto at = [&](int a, int b, int c) {
      return double{g_.values[g_.index(i + a, j + b, k + c)]};
    };
    const double x00 = at(0, 0, 0) * (1 - u) + at(1, 0, 0) * u;
    const double x10 = at(0, 1, 0) * (1 - u) + at(1, 1, 0) * u;
    const double x01 = at(0, 0, 1) * (1 - u) + at(1, 0, 1) * u;
    const double x11 = at(0, 1, 1) * (1 - u) + at(1, 1, 1) * u;
    return (x00 * (1 - v) + x10 * v) * (1 - w) + (x01 * (1 - v) + x11 * v) * w;
  }

  Vec3 gradient(Vec3 p) const {
    const double e = 0.5 * g_.spacing_m;
    return Vec3{value(p + Vec3{e, 0, 0}) - value(p - Vec3{e, 0, 0}),
                value(p + Vec3{0, e, 0}) - value(p - Vec3{0, e, 0}),
                value(p + Vec3{0, 0, e}) - value(p - Vec3{0, 0, e})} /
           (2 * e);
  }

  // Newton steps along the gradient onto the zero set, each at most one grid spacing. Where
  // they do not converge within two spacings (the field is flat beyond the closing radius
  // outside), the point stays where it was: a remesher's midpoint sent far away would make
  // its edges longer at every split.
  Vec3 project(Vec3 start) const {
    Vec3 p = start;
    for (int it = 0; it < 8; ++it) {
      const double d = value(p);
      if (std::abs(d) < 1e-6 * g_.spacing_m) break;
      const Vec3 grad = gradient(p);
      const double g2 = squared_norm(grad);
      if (g2 < 1e-12) break;
      Vec3 step = (d / g2) * grad;
      const double len = norm(step);
      if (len > g_.spacing_m) step = (g_.spacing_m / len) * step;
      p -= step;
    }
    const bool converged = std::abs(value(p)) < 0.05 * g_.spacing_m;
    return converged && distance(p, start) < 2 * g_.spacing_m ? p : start;
  }

 private:
  const ScalarGrid& g_;
};

}  // namespace

Status WrapSettings::validate() const {
  if (!(voxel_m > 0) || !(closing_radius_m > 0)) {
    return absl::InvalidArgumentError("wrap: voxel_m and closing_radius_m must be positive");
  }
  if (closing_radius_m < 2 * voxel_m) {
    return absl::InvalidArgumentError(absl::StrCat("wrap: closing_radius_m (", closing_radius_m,
                                                   ") must be at least twice voxel_m (", voxel_m,
                                                   ")"));
  }
  if (target_vertices < 100 || target_vertices > 100000) {
    return absl::InvalidArgumentError(
        absl::StrCat("wrap: target_vertices is ", target_vertices, "; must be 100 to 100000"));
  }
  if (!(lift_m >= 0 && lift_m < closing_radius_m)) {
    return absl::InvalidArgumentError("wrap: lift_m must be in [0, closing_radius_m)");
  }
  if (max_grid_nodes < 1000) return absl::InvalidArgumentError("wrap: max_grid_nodes < 1000");
  return absl::OkStatus();
}

StatusOr<TriangleMesh> wrap_scan(const TriangleMesh& scan, const WrapSettings& settings,
                                 WrapReport* report) {
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  if (scan.faces.empty()) return absl::InvalidArgumentError("wrap: the scan has no faces");
  const Stopwatch watch;
  Bounds box;
  for (const Face& f : scan.faces) {
    for (const int32_t v : f) {
      const Vec3 p = scan.positions[v];
      box.min = min3(box.min, p);
      box.max = max3(box.max, p);
    }
  }
  const double r = settings.closing_radius_m;
  double h = settings.voxel_m;
  const auto dims = [&](double spacing) {
    const Vec3 s = box.size() + Vec3{1, 1, 1} * 2 * (r + 3 * spacing);
    return std::array<int, 3>{static_cast<int>(std::ceil(s.x / spacing)) + 1,
                              static_cast<int>(std::ceil(s.y / spacing)) + 1,
                              static_cast<int>(std::ceil(s.z / spacing)) + 1};
  };
  std::array<int, 3> n = dims(h);
  for (int grow = 0; grow < 8; ++grow) {
    const double nodes = static_cast<double>(n[0]) * n[1] * n[2];
    if (nodes <= static_cast<double>(settings.max_grid_nodes)) break;
    h *= std::cbrt(nodes / static_cast<double>(settings.max_grid_nodes)) * 1.01;
    n = dims(h);
  }
  if (2 * h > r) {
    return absl::InvalidArgumentError(absl::StrCat(
        "wrap: the scan's box (", box.size().x, " x ", box.size().y, " x ", box.size().z,
        " m) needs a grid spacing of ", h, " m, more than half the closing radius"));
  }
  ScalarGrid grid;
  grid.origin = box.min - Vec3{1, 1, 1} * (r + 3 * h);
  grid.spacing_m = h;
  grid.nx = n[0];
  grid.ny = n[1];
  grid.nz = n[2];
  const int64_t total = static_cast<int64_t>(n[0]) * n[1] * n[2];

  const auto node_point = [&](int64_t id) {
    const int i = static_cast<int>(id % n[0]);
    const int j = static_cast<int>((id / n[0]) % n[1]);
    const int k = static_cast<int>(id / (static_cast<int64_t>(n[0]) * n[1]));
    return grid.origin + h * Vec3{double(i), double(j), double(k)};
  };
  const auto face_distance = [&](int32_t f, Vec3 p) {
    const Face& t = scan.faces[f];
    return norm(
        point_triangle_closest(p, scan.positions[t[0]], scan.positions[t[1]], scan.positions[t[2]])
            .point -
        p);
  };

  // 1. The nodes within 1.5 spacings of a scan triangle, each with its closest triangle; every
  // other node's distance to the scan is its distance to the closest triangle of its nearest
  // such node (a feature transform: near-exact, where a distance transform of the nodes alone
  // would be off by up to a spacing).
  std::vector<uint8_t> near(total, 0);
  std::vector<int32_t> near_face(total, -1);
  std::vector<float> near_distance(total, kFar);
  for (int32_t fi = 0; fi < static_cast<int32_t>(scan.faces.size()); ++fi) {
    const Face& f = scan.faces[fi];
    const Vec3 a = scan.positions[f[0]], b = scan.positions[f[1]], c = scan.positions[f[2]];
    const Vec3 lo = (min3(min3(a, b), c) - grid.origin) / h;
    const Vec3 hi = (max3(max3(a, b), c) - grid.origin) / h;
    for (int k = std::max(0, static_cast<int>(std::floor(lo.z)) - 1);
         k <= std::min(n[2] - 1, static_cast<int>(std::ceil(hi.z)) + 1); ++k) {
      for (int j = std::max(0, static_cast<int>(std::floor(lo.y)) - 1);
           j <= std::min(n[1] - 1, static_cast<int>(std::ceil(hi.y)) + 1); ++j) {
        for (int i = std::max(0, static_cast<int>(std::floor(lo.x)) - 1);
             i <= std::min(n[0] - 1, static_cast<int>(std::ceil(hi.x)) + 1); ++i) {
          const int64_t id = grid.index(i, j, k);
          const double d = face_distance(fi, node_point(id));
          if (d <= 1.5 * h && d < near_distance[id]) {
            near[id] = 1;
            near_distance[id] = static_cast<float>(d);
            near_face[id] = fi;
          }
        }
      }
    }
  }
  std::vector<float> dist(total);
  {
    const std::vector<int64_t> feature = nearest_node(near, n[0], n[1], n[2]);
    for (int64_t id = 0; id < total; ++id) {
      dist[id] = static_cast<float>(face_distance(near_face[feature[id]], node_point(id)));
    }
  }

  // 2. The outside: flood fill from the border through nodes farther than r from the scan.
  std::vector<uint8_t> outside(total, 0);
  std::vector<int64_t> queue;
  const auto seed = [&](int i, int j, int k) {
    const int64_t id = grid.index(i, j, k);
    if (!outside[id] && dist[id] > r) {
      outside[id] = 1;
      queue.push_back(id);
    }
  };
  for (int k = 0; k < n[2]; ++k) {
    for (int j = 0; j < n[1]; ++j) {
      for (int i = 0; i < n[0]; ++i) {
        if (i == 0 || j == 0 || k == 0 || i == n[0] - 1 || j == n[1] - 1 || k == n[2] - 1) {
          seed(i, j, k);
        }
      }
    }
  }
  for (size_t q = 0; q < queue.size(); ++q) {
    const int64_t id = queue[q];
    const int i = static_cast<int>(id % n[0]);
    const int j = static_cast<int>((id / n[0]) % n[1]);
    const int k = static_cast<int>(id / (static_cast<int64_t>(n[0]) * n[1]));
    if (i > 0) seed(i - 1, j, k);
    if (i + 1 < n[0]) seed(i + 1, j, k);
    if (j > 0) seed(i, j - 1, k);
    if (j + 1 < n[1]) seed(i, j + 1, k);
    if (k > 0) seed(i, j, k - 1);
    if (k + 1 < n[2]) seed(i, j, k + 1);
  }
  const int64_t outside_nodes = static_cast<int64_t>(queue.size());

  // 3. The closing, lifted: r - lift minus the distance to the region farther than r from the
  // scan (negative inside). That distance is measured to the nearest outside node q, less q's own
  // margin past r, so the outside's quantised border does not push the wrap out.
  {
    const std::vector<int64_t> feature = nearest_node(outside, n[0], n[1], n[2]);
    grid.values.resize(total);
    for (int64_t id = 0; id < total; ++id) {
      const int64_t q = feature[id];
      const double to_region =
          std::max(0.0, distance(node_point(id), node_point(q)) - (double{dist[q]} - r));
      grid.values[id] = static_cast<float>(r - settings.lift_m - to_region);
    }
  }

  // 4. Triangles at control resolution.
  const PolygonSoup soup = largest_component(marching_tetrahedra(grid));
  if (soup.faces.empty()) {
    return absl::FailedPreconditionError(
        "wrap: the scan encloses no volume (its closing leaves no surface)");
  }
  const GridField field(grid);
  const RemeshSurface surface{[&](Vec3 p) { return field.project(p); }, [](Vec3) { return 1.0; }};
  const PolygonSoup remeshed = remesh_isotropic(soup, settings.target_vertices, surface);
  TriangleMesh out;
  out.positions = remeshed.positions;
  out.faces = remeshed.faces;
  compute_vertex_normals(out);
  if (report != nullptr) {
    report->grid = n;
    report->voxel_m = h;
    report->outside_nodes = outside_nodes;
    report->genus = static_cast<int>(analyze_topology(out).genus);
    report->seconds = watch.seconds();
  }
  return out;
}

}  // namespace scanrig
