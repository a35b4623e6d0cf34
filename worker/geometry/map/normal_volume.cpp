#include "map/normal_volume.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace scanrig {
namespace {

double det3(Vec3 x, Vec3 y, Vec3 z) { return dot(x, cross(y, z)); }

// Real roots of A t^3 + B t^2 + C t + D on [-1, 1]. The interval is cut at the critical points
// (roots of the derivative) into monotone pieces and each sign change is refined with the
// Illinois variant of regula falsi, which stays bracketed however degenerate the leading
// coefficients are (flat regions, where all normals agree, make the cubic linear).
int cubic_roots_in_unit_interval(double A, double B, double C, double D, double roots[3]) {
  auto f = [&](double t) { return ((A * t + B) * t + C) * t + D; };
  double cuts[4];
  int ncuts = 0;
  cuts[ncuts++] = -1;
  // Derivative 3A t^2 + 2B t + C.
  const double qa = 3 * A, qb = 2 * B, qc = C;
  const double scale = std::max({std::abs(qa), std::abs(qb), std::abs(qc)});
  if (scale > 0) {
    if (std::abs(qa) > 1e-14 * scale) {
      const double disc = qb * qb - 4 * qa * qc;
      if (disc > 0) {
        const double s = std::sqrt(disc);
        const double q = -0.5 * (qb + std::copysign(s, qb));
        double r1 = q / qa, r2 = q != 0 ? qc / q : r1;
        if (r1 > r2) std::swap(r1, r2);
        if (r1 > -1 && r1 < 1) cuts[ncuts++] = r1;
        if (r2 > -1 && r2 < 1 && r2 != r1) cuts[ncuts++] = r2;
      }
    } else if (std::abs(qb) > 1e-14 * scale) {
      const double r = -qc / qb;
      if (r > -1 && r < 1) cuts[ncuts++] = r;
    }
  }
  cuts[ncuts++] = 1;
  int n = 0;
  const double tol = 1e-12;  // in t = d / max_distance: 5e-14 m at 5 cm
  for (int i = 0; i + 1 < ncuts; ++i) {
    double lo = cuts[i], hi = cuts[i + 1];
    double flo = f(lo), fhi = f(hi);
    if (flo == 0) {
      if (n == 0 || std::abs(roots[n - 1] - lo) > tol) roots[n++] = lo;
      continue;
    }
    if (fhi == 0) {
      if (i + 2 == ncuts) roots[n++] = hi;  // interior cuts are handled as the next `lo`
      continue;
    }
    if ((flo < 0) == (fhi < 0)) continue;
    // Safeguarded Newton (Numerical Recipes' rtsafe): Newton steps while they stay inside the
    // bracket and shrink it fast enough, bisection otherwise. Terminates on the step size, not
    // on the bracket width, which rounding can keep from ever reaching the tolerance.
    if (flo > 0) {
      std::swap(lo, hi);  // orient so that f(lo) < 0 < f(hi)
    }
    double t = 0.5 * (lo + hi), dx_old = std::abs(hi - lo), dx = dx_old;
    double ft = f(t), dft = (3 * A * t + 2 * B) * t + C;
    for (int it = 0; it < 60; ++it) {
      if ((((t - hi) * dft - ft) * ((t - lo) * dft - ft) > 0) ||
          std::abs(2 * ft) > std::abs(dx_old * dft)) {
        dx_old = dx;
        dx = 0.5 * (hi - lo);
        t = lo + dx;
      } else {
        dx_old = dx;
        dx = ft / dft;
        t -= dx;
      }
      if (std::abs(dx) < tol) break;
      ft = f(t);
      dft = (3 * A * t + 2 * B) * t + C;
      if (ft == 0) break;
      if (ft < 0) {
        lo = t;
      } else {
        hi = t;
      }
    }
    lo = hi = t;
    roots[n++] = 0.5 * (lo + hi);
    if (n == 3) break;
  }
  return n;
}

struct Box {
  Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  void add(Vec3 p) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  }
};

constexpr double kInsideTolerance = 1e-9;

}  // namespace

int solve_normal_volume_face(const TriangleMesh& control, const std::vector<Vec3>& normals,
                             int32_t face, Vec3 p, double max_distance_m,
                             NormalVolumeCoordinates out[3]) {
  const Face& f = control.faces[face];
  const Vec3 c0 = control.positions[f[0]] - p, c1 = control.positions[f[1]] - p,
             c2 = control.positions[f[2]] - p;
  const Vec3 n0 = normals[f[0]], n1 = normals[f[1]], n2 = normals[f[2]];
  // det[c0 + d n0, c1 + d n1, c2 + d n2] = k3 d^3 + k2 d^2 + k1 d + k0, multilinear in columns.
  const double k0 = det3(c0, c1, c2);
  const double k1 = det3(n0, c1, c2) + det3(c0, n1, c2) + det3(c0, c1, n2);
  const double k2 = det3(c0, n1, n2) + det3(n0, c1, n2) + det3(n0, n1, c2);
  const double k3 = det3(n0, n1, n2);
  const double L = max_distance_m;
  double t[3];
  const int nt = cubic_roots_in_unit_interval(k3 * L * L * L, k2 * L * L, k1 * L, k0, t);
  int n = 0;
  for (int i = 0; i < nt; ++i) {
    const double d = t[i] * L;
    const Vec3 q0 = c0 + d * n0, q1 = c1 + d * n1, q2 = c2 + d * n2;  // relative to p
    // p (the origin here) = a q0 + b q1 + (1 - a - b) q2 in the displaced plane.
    const Vec3 e1 = q0 - q2, e2 = q1 - q2, w = -q2;
    const double g11 = dot(e1, e1), g12 = dot(e1, e2), g22 = dot(e2, e2);
    const double det = g11 * g22 - g12 * g12;
    if (!(det > 1e-30 * (g11 * g22))) continue;  // the displaced triangle is degenerate
    const double r1 = dot(w, e1), r2 = dot(w, e2);
    out[n++] = {face, (r1 * g22 - r2 * g12) / det, (r2 * g11 - r1 * g12) / det, d};
  }
  return n;
}

struct NormalVolumeMapper::Impl {
  TriangleMesh control;  // positions + faces only
  std::vector<Vec3> normals;
  double max_distance = 0;
  double fold_tolerance = 0;
  // Uniform grid over the normal-volume boxes, cells in CSR form.
  Vec3 origin;
  double cell = 1;
  int nx = 1, ny = 1, nz = 1;
  std::vector<int32_t> cell_start;  // size nx*ny*nz + 1
  std::vector<int32_t> cell_faces;
  std::vector<Box> boxes;  // per face: cheap rejection before the cubic
  // Per face, a second rejection test: p = pc + d nc projects into the face's plane within
  // |d| max_i |n_i - (n_i . N) N| of pc, i.e. inside the triangle grown by that margin.
  struct PlaneTest {
    Vec3 origin, e1, e2;   // corner 2, corner 0 - corner 2, corner 1 - corner 2
    double i11, i12, i22;  // inverse Gram matrix of (e1, e2)
    double margin[3];      // barycentric slack per corner
    bool usable;
  };
  std::vector<PlaneTest> planes;

  int64_t cell_index(int ix, int iy, int iz) const {
    return (static_cast<int64_t>(iz) * ny + iy) * nx + ix;
  }
  int clampi(double v, int n) const {
    return std::clamp(static_cast<int>(std::floor(v)), 0, n - 1);
  }
};

NormalVolumeMapper::NormalVolumeMapper(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
NormalVolumeMapper::NormalVolumeMapper(NormalVolumeMapper&&) noexcept = default;
NormalVolumeMapper& NormalVolumeMapper::operator=(NormalVolumeMapper&&) noexcept = default;
NormalVolumeMapper::~NormalVolumeMapper() = default;

const std::vector<Vec3>& NormalVolumeMapper::normals() const { return impl_->normals; }
double NormalVolumeMapper::max_distance_m() const { return impl_->max_distance; }

StatusOr<NormalVolumeMapper> NormalVolumeMapper::build(const TriangleMesh& control,
                                                       double max_distance_m,
                                                       double fold_tolerance_m) {
  if (!(max_distance_m > 0) || !std::isfinite(max_distance_m)) {
    return absl::InvalidArgumentError("normal volume: max_distance_m must be > 0");
  }
  if (!(fold_tolerance_m >= 0)) {
    return absl::InvalidArgumentError("normal volume: fold_tolerance_m must be >= 0");
  }
  if (control.faces.empty()) return absl::InvalidArgumentError("normal volume: no faces");
  auto impl = std::make_unique<Impl>();
  impl->control.positions = control.positions;
  impl->control.faces = control.faces;
  SCANRIG_ASSIGN_OR_RETURN(impl->normals, control_vertex_normals(control));
  impl->max_distance = max_distance_m;
  impl->fold_tolerance = fold_tolerance_m;

  const int32_t nf = control.face_count();
  std::vector<Box> boxes(nf);
  Box all;
  double extent_sum = 0;
  for (int32_t fi = 0; fi < nf; ++fi) {
    const Face& f = control.faces[fi];
    for (int k = 0; k < 3; ++k) {
      const Vec3 v = control.positions[f[k]], nv = impl->normals[f[k]];
      boxes[fi].add(v + max_distance_m * nv);
      boxes[fi].add(v - max_distance_m * nv);
    }
    all.add(boxes[fi].lo);
    all.add(boxes[fi].hi);
    const Vec3 s = boxes[fi].hi - boxes[fi].lo;
    extent_sum += std::max({s.x, s.y, s.z});
  }
  // Cells about the size of an average box: each box touches a few cells, each cell a few
  // boxes. Capped so that a huge max_distance cannot allocate an absurd grid.
  const Vec3 size = all.hi - all.lo;
  double cell = std::max(extent_sum / nf, 1e-9);
  constexpr double kMaxCells = 4e6;
  while ((size.x / cell + 1) * (size.y / cell + 1) * (size.z / cell + 1) > kMaxCells) cell *= 1.5;
  impl->origin = all.lo;
  impl->cell = cell;
  impl->nx = static_cast<int>(size.x / cell) + 1;
  impl->ny = static_cast<int>(size.y / cell) + 1;
  impl->nz = static_cast<int>(size.z / cell) + 1;
  const int64_t ncell = static_cast<int64_t>(impl->nx) * impl->ny * impl->nz;
  std::vector<int32_t> counts(ncell + 1, 0);
  auto for_cells = [&](const Box& b, auto&& fn) {
    const Impl& g = *impl;
    const int x0 = g.clampi((b.lo.x - g.origin.x) / cell, g.nx),
              x1 = g.clampi((b.hi.x - g.origin.x) / cell, g.nx);
    const int y0 = g.clampi((b.lo.y - g.origin.y) / cell, g.ny),
              y1 = g.clampi((b.hi.y - g.origin.y) / cell, g.ny);
    const int z0 = g.clampi((b.lo.z - g.origin.z) / cell, g.nz),
              z1 = g.clampi((b.hi.z - g.origin.z) / cell, g.nz);
    for (int z = z0; z <= z1; ++z)
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) fn(g.cell_index(x, y, z));
  };
  for (int32_t fi = 0; fi < nf; ++fi) for_cells(boxes[fi], [&](int64_t c) { ++counts[c + 1]; });
  for (int64_t c = 0; c < ncell; ++c) counts[c + 1] += counts[c];
  impl->cell_start = counts;
  impl->cell_faces.resize(counts.back());
  for (int32_t fi = 0; fi < nf; ++fi) {
    for_cells(boxes[fi], [&](int64_t c) { impl->cell_faces[counts[c]++] = fi; });
  }
  impl->boxes = std::move(boxes);
  impl->planes.resize(nf);
  for (int32_t fi = 0; fi < nf; ++fi) {
    const Face& f = control.faces[fi];
    Impl::PlaneTest& t = impl->planes[fi];
    const Vec3 x0 = control.positions[f[0]], x1 = control.positions[f[1]],
               x2 = control.positions[f[2]];
    t.origin = x2;
    t.e1 = x0 - x2;
    t.e2 = x1 - x2;
    const Vec3 n = cross(t.e1, t.e2);
    const double area2 = norm(n);
    const double g11 = dot(t.e1, t.e1), g12 = dot(t.e1, t.e2), g22 = dot(t.e2, t.e2);
    const double det = g11 * g22 - g12 * g12;
    t.usable = area2 > 0 && det > 1e-12 * g11 * g22;
    if (!t.usable) continue;
    const Vec3 N = n / area2;
    double spread = 0;
    for (int k = 0; k < 3; ++k) {
      const Vec3 nk = impl->normals[f[k]];
      spread = std::max(spread, norm(nk - dot(nk, N) * N));
    }
    // 1 % and 1 um of extra slack cover rounding; the test only needs to be conservative.
    const double margin = max_distance_m * spread * 1.01 + 1e-6;
    t.i11 = g22 / det;
    t.i12 = -g12 / det;
    t.i22 = g11 / det;
    const double edge[3] = {norm(x1 - x2), norm(x2 - x0), norm(x0 - x1)};  // opposite corner k
    for (int k = 0; k < 3; ++k) t.margin[k] = margin * edge[k] / area2;    // margin / height_k
  }
  return NormalVolumeMapper(std::move(impl));
}

NormalVolumeMapping NormalVolumeMapper::map(Vec3 p) const {
  const Impl& g = *impl_;
  NormalVolumeMapping out;
  const double fx = (p.x - g.origin.x) / g.cell, fy = (p.y - g.origin.y) / g.cell,
               fz = (p.z - g.origin.z) / g.cell;
  if (!(fx >= 0 && fy >= 0 && fz >= 0 && fx < g.nx && fy < g.ny && fz < g.nz)) return out;
  const int64_t c = g.cell_index(static_cast<int>(fx), static_cast<int>(fy), static_cast<int>(fz));
  // Up to a handful of distinct displacements; more is pathological and still counts as a fold.
  double found_d[8];
  int nfound = 0;
  for (int32_t i = g.cell_start[c]; i < g.cell_start[c + 1]; ++i) {
    const int32_t face = g.cell_faces[i];
    // The normal volume for |d| <= max_distance is inside the convex hull of the six offset
    // corners (each displaced triangle's corners are convex combinations of them), so its box
    // is a valid rejection test.
    const Box& box = g.boxes[face];
    if (p.x < box.lo.x || p.y < box.lo.y || p.z < box.lo.z || p.x > box.hi.x || p.y > box.hi.y ||
        p.z > box.hi.z) {
      continue;
    }
    const Impl::PlaneTest& t = g.planes[face];
    if (t.usable) {
      const Vec3 w = p - t.origin;
      const double r1 = dot(w, t.e1), r2 = dot(w, t.e2);
      const double a = t.i11 * r1 + t.i12 * r2, b = t.i12 * r1 + t.i22 * r2;
      if (a < -t.margin[0] || b < -t.margin[1] || 1 - a - b < -t.margin[2]) continue;
    }
    NormalVolumeCoordinates sol[3];
    const int ns = solve_normal_volume_face(g.control, g.normals, face, p, g.max_distance, sol);
    for (int k = 0; k < ns; ++k) {
      const NormalVolumeCoordinates& s = sol[k];
      if (s.a < -kInsideTolerance || s.b < -kInsideTolerance || 1 - s.a - s.b < -kInsideTolerance) {
        continue;
      }
      if (!out.coordinates.valid() || std::abs(s.d) < std::abs(out.coordinates.d)) {
        out.coordinates = s;
      }
      bool same = false;
      for (int j = 0; j < nfound; ++j)
        same = same || std::abs(found_d[j] - s.d) <= g.fold_tolerance;
      if (!same && nfound < 8) found_d[nfound++] = s.d;
    }
  }
  out.solutions = nfound;
  return out;
}

}  // namespace scanrig
