#include "register/medial_surface.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace scanrig {
namespace {

struct Grid {
  int nx = 0, ny = 0, nz = 0;
  double h = 0;
  Vec3 origin;  // centre of voxel (0, 0, 0)
  int64_t size() const { return int64_t{nx} * ny * nz; }
  int64_t index(int x, int y, int z) const { return x + int64_t{nx} * (y + int64_t{ny} * z); }
  bool cell(Vec3 p, int* x, int* y, int* z) const {
    *x = static_cast<int>(std::floor((p.x - origin.x) / h + 0.5));
    *y = static_cast<int>(std::floor((p.y - origin.y) / h + 0.5));
    *z = static_cast<int>(std::floor((p.z - origin.z) / h + 0.5));
    return *x >= 0 && *y >= 0 && *z >= 0 && *x < nx && *y < ny && *z < nz;
  }
  Vec3 centre(int64_t i) const {
    const int x = static_cast<int>(i % nx);
    const int y = static_cast<int>((i / nx) % ny);
    const int z = static_cast<int>(i / (int64_t{nx} * ny));
    return origin + h * Vec3{double(x), double(y), double(z)};
  }
};

// Box (26-neighbourhood, radius r) dilation, separable: one sliding maximum per axis.
void dilate(const Grid& g, int r, std::vector<uint8_t>* v) {
  if (r <= 0) return;
  std::vector<uint8_t> tmp(v->size());
  const int dims[3] = {g.nx, g.ny, g.nz};
  const int64_t strides[3] = {1, g.nx, int64_t{g.nx} * g.ny};
  for (int axis = 0; axis < 3; ++axis) {
    std::fill(tmp.begin(), tmp.end(), 0);
    const int64_t s = strides[axis];
    const int n = dims[axis];
    for (int64_t i = 0; i < g.size(); ++i) {
      if (!(*v)[i]) continue;
      const int c = static_cast<int>((i / s) % n);
      const int lo = std::max(0, c - r), hi = std::min(n - 1, c + r);
      for (int k = lo; k <= hi; ++k) tmp[i + (k - c) * s] = 1;
    }
    v->swap(tmp);
  }
}

// Marks (value 1) everything 6-connected to the grid's border through voxels where v == 0.
std::vector<uint8_t> outside_of(const Grid& g, const std::vector<uint8_t>& v) {
  std::vector<uint8_t> out(v.size(), 0);
  std::vector<int64_t> stack;
  auto push = [&](int x, int y, int z) {
    const int64_t i = g.index(x, y, z);
    if (!v[i] && !out[i]) {
      out[i] = 1;
      stack.push_back(i);
    }
  };
  for (int z = 0; z < g.nz; ++z)
    for (int y = 0; y < g.ny; ++y)
      for (int x = 0; x < g.nx; ++x) {
        if (x == 0 || y == 0 || z == 0 || x == g.nx - 1 || y == g.ny - 1 || z == g.nz - 1) {
          push(x, y, z);
        }
      }
  while (!stack.empty()) {
    const int64_t i = stack.back();
    stack.pop_back();
    const int x = static_cast<int>(i % g.nx);
    const int y = static_cast<int>((i / g.nx) % g.ny);
    const int z = static_cast<int>(i / (int64_t{g.nx} * g.ny));
    if (x > 0) push(x - 1, y, z);
    if (x + 1 < g.nx) push(x + 1, y, z);
    if (y > 0) push(x, y - 1, z);
    if (y + 1 < g.ny) push(x, y + 1, z);
    if (z > 0) push(x, y, z - 1);
    if (z + 1 < g.nz) push(x, y, z + 1);
  }
  return out;
}

// ---- Topology of a 3x3x3 neighbourhood (position p = dx + 3 dy + 9 dz, offsets 0..2) ---------

struct NeighbourTables {
  std::array<std::vector<int>, 27> adj26;  // 26-adjacent positions inside the cube
  std::array<std::vector<int>, 27> adj6;   // 6-adjacent positions inside the cube
  std::array<bool, 27> in18{};             // face or edge neighbour of the centre
  std::array<bool, 27> in6{};              // face neighbour of the centre
};

const NeighbourTables& tables() {
  static const NeighbourTables t = [] {
    NeighbourTables n;
    for (int p = 0; p < 27; ++p) {
      const int px = p % 3, py = (p / 3) % 3, pz = p / 9;
      const int d = std::abs(px - 1) + std::abs(py - 1) + std::abs(pz - 1);
      n.in18[p] = d >= 1 && d <= 2;
      n.in6[p] = d == 1;
      for (int q = 0; q < 27; ++q) {
        if (q == p) continue;
        const int qx = q % 3, qy = (q / 3) % 3, qz = q / 9;
        const int ax = std::abs(px - qx), ay = std::abs(py - qy), az = std::abs(pz - qz);
        if (ax <= 1 && ay <= 1 && az <= 1) n.adj26[p].push_back(q);
        if (ax + ay + az == 1) n.adj6[p].push_back(q);
      }
    }
    return n;
  }();
  return t;
}

// Number of 26-components of the object among the 26 neighbours.
int t26(const std::array<bool, 27>& obj) {
  const NeighbourTables& t = tables();
  std::array<bool, 27> seen{};
  int comps = 0;
  int stack[27];
  for (int s = 0; s < 27; ++s) {
    if (s == 13 || !obj[s] || seen[s]) continue;
    ++comps;
    int top = 0;
    stack[top++] = s;
    seen[s] = true;
    while (top > 0) {
      const int p = stack[--top];
      for (int q : t.adj26[p]) {
        if (q != 13 && obj[q] && !seen[q]) {
          seen[q] = true;
          stack[top++] = q;
        }
      }
    }
  }
  return comps;
}

// Number of 6-components of the background within the 18-neighbourhood that touch a face
// neighbour of the centre.
int t6bar(const std::array<bool, 27>& obj) {
  const NeighbourTables& t = tables();
  std::array<bool, 27> seen{};
  int comps = 0;
  int stack[27];
  for (int s = 0; s < 27; ++s) {
    if (!t.in6[s] || obj[s] || seen[s]) continue;
    ++comps;
    int top = 0;
    stack[top++] = s;
    seen[s] = true;
    while (top > 0) {
      const int p = stack[--top];
      for (int q : t.adj6[p]) {
        if (t.in18[q] && !obj[q] && !seen[q]) {
          seen[q] = true;
          stack[top++] = q;
        }
      }
    }
  }
  return comps;
}

void thin(const Grid& g, std::vector<uint8_t>* solid) {
  std::vector<uint8_t>& v = *solid;
  std::vector<uint8_t> anchored(v.size(), 0), queued(v.size(), 0);
  const int64_t sx = 1, sy = g.nx, sz = int64_t{g.nx} * g.ny;
  const int64_t face[6] = {sx, -sx, sy, -sy, sz, -sz};
  auto neighbourhood = [&](int64_t i, std::array<bool, 27>* obj) {
    int count = 0;
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const bool o = v[i + dx * sx + dy * sy + dz * sz] != 0;
          (*obj)[(dx + 1) + 3 * (dy + 1) + 9 * (dz + 1)] = o;
          count += o ? 1 : 0;
        }
    return count - 1;  // without the centre
  };
  std::vector<int64_t> active;
  for (int64_t i = 0; i < g.size(); ++i) {
    if (!v[i]) continue;
    for (int64_t f : face) {
      if (!v[i + f]) {
        active.push_back(i);
        queued[i] = 1;
        break;
      }
    }
  }
  for (int pass = 0; !active.empty(); ++pass) {
    std::vector<int64_t> next;
    for (int64_t f : face) {
      // Candidates are fixed before any removal: otherwise removing one voxel exposes the next
      // in the same direction and the sweep eats whole rows.
      std::vector<int64_t> candidates;
      for (int64_t i : active) {
        if (v[i] && !anchored[i] && !v[i + f]) candidates.push_back(i);
      }
      // Anchors are decided on the state before this sub-iteration's removals, or removing a
      // sheet's edge would make its next voxel look like an edge too and the sheet unravel.
      std::array<bool, 27> obj;
      if (pass >= 2) {
        for (int64_t i : candidates) {
          const int neighbours = neighbourhood(i, &obj);
          if (neighbours == 1 || t6bar(obj) >= 2) anchored[i] = 1;  // a sheet or a line end
        }
      }
      for (int64_t i : candidates) {
        if (anchored[i]) continue;
        const int neighbours = neighbourhood(i, &obj);
        if (neighbours == 0 || t6bar(obj) != 1 || t26(obj) != 1) continue;
        v[i] = 0;
        for (int dz = -1; dz <= 1; ++dz)
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              const int64_t j = i + dx * sx + dy * sy + dz * sz;
              if (v[j] && !anchored[j] && !queued[j]) {
                queued[j] = 1;
                next.push_back(j);
              }
            }
      }
    }
    for (int64_t i : active) queued[i] = 0;
    for (int64_t i : next) queued[i] = 0;
    // Voxels of `active` that survived stay candidates only if a neighbour changed, which put
    // them in `next` already.
    std::sort(next.begin(), next.end());
    next.erase(std::unique(next.begin(), next.end()), next.end());
    for (int64_t i : next) queued[i] = 1;
    active.swap(next);
  }
}

}  // namespace

StatusOr<MedialSurface> compute_medial_surface(const TriangleMesh* mesh, const PointCloud* cloud,
                                               const MedialSurfaceSettings& settings) {
  const bool use_mesh = mesh != nullptr && !mesh->positions.empty() && !mesh->faces.empty();
  const bool use_cloud = !use_mesh && cloud != nullptr && !cloud->positions.empty();
  if (!use_mesh && !use_cloud) {
    return absl::FailedPreconditionError(
        "the medial surface needs a scan (a mesh or a point cloud), and it is empty");
  }
  const std::vector<Vec3>& pts = use_mesh ? mesh->positions : cloud->positions;
  Bounds b;
  for (const Vec3& p : pts) {
    if (!is_finite(p)) {
      return absl::InvalidArgumentError("the scan has a non-finite coordinate");
    }
    for (int k = 0; k < 3; ++k) {
      b.min[k] = std::min(b.min[k], p[k]);
      b.max[k] = std::max(b.max[k], p[k]);
    }
  }
  const int pad = settings.closing_radius_voxels + 2;
  Grid g;
  g.h = settings.voxel_size_m;
  for (int attempt = 0; attempt < 8; ++attempt) {
    const Vec3 ext = b.size();
    g.nx = static_cast<int>(std::ceil(ext.x / g.h)) + 1 + 2 * pad;
    g.ny = static_cast<int>(std::ceil(ext.y / g.h)) + 1 + 2 * pad;
    g.nz = static_cast<int>(std::ceil(ext.z / g.h)) + 1 + 2 * pad;
    if (g.size() <= settings.max_voxels) break;
    g.h *= 1.05 * std::cbrt(static_cast<double>(g.size()) / settings.max_voxels);
  }
  if (g.size() > settings.max_voxels) {
    return absl::ResourceExhaustedError(absl::StrCat("the scan's voxel grid needs ", g.size(),
                                                     " voxels, more than the limit of ",
                                                     settings.max_voxels));
  }
  g.origin = b.min - (pad * g.h) * Vec3{1, 1, 1};

  std::vector<uint8_t> occupied(g.size(), 0);
  auto splat = [&](Vec3 p) {
    int x, y, z;
    if (g.cell(p, &x, &y, &z)) occupied[g.index(x, y, z)] = 1;
  };
  if (use_mesh) {
    int64_t samples = 0;
    for (const Face& f : mesh->faces) {
      for (int k = 0; k < 3; ++k) {
        if (f[k] < 0 || f[k] >= mesh->vertex_count()) {
          return absl::InvalidArgumentError("the scan mesh has a triangle with a bad vertex index");
        }
      }
      const Vec3 a = pts[f[0]], e1 = pts[f[1]] - a, e2 = pts[f[2]] - a;
      const double longest = std::max({norm(e1), norm(e2), norm(e2 - e1)});
      const int n = std::max(1, static_cast<int>(std::ceil(longest / (0.5 * g.h))));
      samples += int64_t{n + 1} * (n + 2) / 2;
      if (samples > settings.max_samples) {
        return absl::ResourceExhaustedError(
            "the scan mesh's triangles are too large to voxelise within the sample limit");
      }
      for (int i = 0; i <= n; ++i)
        for (int j = 0; i + j <= n; ++j) splat(a + (double(i) / n) * e1 + (double(j) / n) * e2);
    }
  } else {
    for (const Vec3& p : pts) splat(p);
  }

  // Closing: dilate, fill the outside, dilate the outside back.
  std::vector<uint8_t> dilated = occupied;
  dilate(g, settings.closing_radius_voxels, &dilated);
  std::vector<uint8_t> outside = outside_of(g, dilated);
  dilate(g, settings.closing_radius_voxels, &outside);
  std::vector<uint8_t> solid(g.size(), 0);
  MedialSurface result;
  result.voxel_size_m = g.h;
  for (int64_t i = 0; i < g.size(); ++i) {
    solid[i] = outside[i] ? 0 : 1;
    result.solid_voxel_count += solid[i];
  }
  // Keep the grid's outermost layer empty so neighbourhood reads stay inside.
  for (int z = 0; z < g.nz; ++z)
    for (int y = 0; y < g.ny; ++y)
      for (int x = 0; x < g.nx; ++x) {
        if (x == 0 || y == 0 || z == 0 || x == g.nx - 1 || y == g.ny - 1 || z == g.nz - 1) {
          solid[g.index(x, y, z)] = 0;
        }
      }
  if (result.solid_voxel_count == 0) {
    return absl::FailedPreconditionError(
        "the scan encloses no volume at the medial-surface voxel size (is it a closed body?)");
  }
  thin(g, &solid);
  for (int64_t i = 0; i < g.size(); ++i) {
    if (solid[i]) result.voxel_centres.push_back(g.centre(i));
  }
  return result;
}

StatusOr<RayHit> closest_point_on_ray(const MedialSurface& medial, const LandmarkRay& ray) {
  if (medial.voxel_centres.empty()) {
    return absl::FailedPreconditionError("the scan's medial surface is empty");
  }
  const Vec3 d = normalized(ray.direction);
  auto perp = [&](Vec3 c, double* t) {
    *t = std::max(0.0, dot(c - ray.origin, d));
    return distance(c, ray.origin + *t * d);
  };
  double best = 1e300;
  for (const Vec3& c : medial.voxel_centres) {
    double t;
    best = std::min(best, perp(c, &t));
  }
  // Within a voxel of the best distance, the first place along the ray.
  const double slack = best + 0.87 * medial.voxel_size_m;
  RayHit hit;
  hit.t_m = 1e300;
  for (const Vec3& c : medial.voxel_centres) {
    double t;
    const double dist = perp(c, &t);
    if (dist <= slack && t < hit.t_m) {
      hit.t_m = t;
      hit.distance_m = dist;
    }
  }
  hit.point = ray.origin + hit.t_m * d;
  hit.distance_m = best;
  return hit;
}

}  // namespace scanrig
