#include "reconstruct/reconstruct.h"

#include <algorithm>
#include <string>
#include <unordered_map>

#include "map/vector_displacement.h"
#include "mesh/validate.h"

namespace scanrig {
namespace {

uint64_t edge_key(int32_t a, int32_t b) {
  if (a > b) std::swap(a, b);
  return (static_cast<uint64_t>(static_cast<uint32_t>(a)) << 32) | static_cast<uint32_t>(b);
}

// The uniform subdivision shared by the scalar and the vector maps: sample(s) gives each grid
// point's value over the control surface (T: a displacement along nc, or an offset in metres);
// a vertex shared by faces that place it differently in the chart (a seam) gets the mean of its
// values; place(v, mean, &binding) then sets its position.
template <class T, class Sample, class Place>
StatusOr<ReconstructedMesh> subdivide(const TriangleMesh& control, int level, const Sample& sample,
                                      const Place& place) {
  if (level < 0 || level > kMaxUniformLevel) {
    return absl::InvalidArgumentError("reconstruct: level must be in [0, " +
                                      std::to_string(kMaxUniformLevel) + "], got " +
                                      std::to_string(level));
  }
  SCANRIG_RETURN_IF_ERROR(validate_control_mesh(control));
  SCANRIG_ASSIGN_OR_RETURN(const std::vector<Vec3> normals, control_vertex_normals(control));
  const int n = 1 << level;
  const int32_t nv = control.vertex_count(), nf = control.face_count();

  // Global vertex ids: control vertices, then n - 1 per edge (from its lower-id end), then the
  // interior of each face.
  std::unordered_map<uint64_t, int32_t> edge_index;
  edge_index.reserve(static_cast<size_t>(nf) * 2);
  std::vector<std::array<int32_t, 3>> face_edges(nf);
  for (int32_t f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      const int32_t a = control.faces[f][k], b = control.faces[f][(k + 1) % 3];
      auto [it, inserted] =
          edge_index.emplace(edge_key(a, b), static_cast<int32_t>(edge_index.size()));
      face_edges[f][k] = it->second;  // edge k joins corners k and k + 1
    }
  }
  const int64_t ne = static_cast<int64_t>(edge_index.size());
  const int64_t interior_per_face = static_cast<int64_t>(n - 1) * (n - 2) / 2;
  const int64_t total_vertices = nv + ne * (n - 1) + nf * interior_per_face;
  const int64_t grid = static_cast<int64_t>(n + 1) * (n + 2) / 2;

  ReconstructedMesh out;
  TriangleMesh& mesh = out.mesh;
  mesh.positions.resize(total_vertices);
  out.binding.assign(total_vertices, NormalVolumeCoordinates{});
  std::vector<T> sum(total_vertices, T{});
  std::vector<int32_t> d_count(total_vertices, 0);
  mesh.faces.reserve(static_cast<size_t>(nf) * n * n);
  mesh.uv_faces.reserve(static_cast<size_t>(nf) * n * n);
  mesh.uvs.reserve(static_cast<size_t>(nf * grid));

  auto local = [n](int i, int j) { return j * (n + 1) - j * (j - 1) / 2 + i; };
  std::vector<int32_t> ids(grid);
  for (int32_t f = 0; f < nf; ++f) {
    const Face& c = control.faces[f];
    const int32_t uv_base = static_cast<int32_t>(mesh.uvs.size());
    // Grid point (i, j): a = i / n (corner 0), b = j / n (corner 1), 1 - a - b (corner 2).
    for (int j = 0; j <= n; ++j) {
      for (int i = 0; i + j <= n; ++i) {
        int32_t id;
        const int k = n - i - j;
        if (i == n) {
          id = c[0];
        } else if (j == n) {
          id = c[1];
        } else if (k == n) {
          id = c[2];
        } else if (k == 0 || i == 0 || j == 0) {
          // On edge e (corners e and e + 1); t = steps from corner e towards corner e + 1.
          int e, t;
          if (k == 0) {
            e = 0, t = j;  // corner 0 -> corner 1
          } else if (i == 0) {
            e = 1, t = k;  // corner 1 -> corner 2
          } else {
            e = 2, t = i;  // corner 2 -> corner 0
          }
          const int32_t from = c[e], to = c[(e + 1) % 3];
          const int steps = from < to ? t : n - t;  // counted from the lower-id end
          id = static_cast<int32_t>(nv + static_cast<int64_t>(face_edges[f][e]) * (n - 1) +
                                    (steps - 1));
        } else {
          // Interior: row-major over (i, j) with i, j >= 1, k >= 1.
          const int jj = j - 1, ii = i - 1, m = n - 3;  // rows of lengths m + 1, m, ...
          const int idx = jj * (m + 1) - jj * (jj - 1) / 2 + ii;
          id = static_cast<int32_t>(nv + ne * (n - 1) +
                                    static_cast<int64_t>(f) * interior_per_face + idx);
        }
        ids[local(i, j)] = id;
        const double a = static_cast<double>(i) / n, b = static_cast<double>(j) / n;
        ControlSample s;
        s.face = f;
        s.a = a;
        s.b = b;
        s.uv = chart_point(control, f, a, b);
        control_point_and_normal(control, normals, f, a, b, &s.pc, &s.nc);
        mesh.uvs.push_back(s.uv);
        sum[id] += sample(s, normals);
        if (d_count[id]++ == 0) {
          out.binding[id] = {f, a, b, 0};
          mesh.positions[id] = s.pc;  // displaced below
        }
      }
    }
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i + j < n; ++i) {
        const int p00 = local(i, j), p10 = local(i + 1, j), p01 = local(i, j + 1);
        mesh.faces.push_back({ids[p00], ids[p10], ids[p01]});
        mesh.uv_faces.push_back({uv_base + p00, uv_base + p10, uv_base + p01});
        if (i + j + 1 < n) {
          const int p11 = local(i + 1, j + 1);
          mesh.faces.push_back({ids[p10], ids[p11], ids[p01]});
          mesh.uv_faces.push_back({uv_base + p10, uv_base + p11, uv_base + p01});
        }
      }
    }
  }
  std::vector<double>& disp = mesh.scalars["displacement_m"];
  disp.resize(total_vertices);
  for (int64_t v = 0; v < total_vertices; ++v) {
    if (d_count[v] == 0) {
      return absl::InternalError("reconstruct: vertex " + std::to_string(v) + " was not placed");
    }
    mesh.positions[v] = place(normals, sum[v] / d_count[v], &out.binding[v]);
    disp[v] = out.binding[v].d;
  }
  return out;
}

}  // namespace

StatusOr<ReconstructedMesh> subdivide_displaced(const TriangleMesh& control, int level,
                                                const DisplacementFunction& displacement) {
  return subdivide<double>(
      control, level,
      [&](const ControlSample& s, const std::vector<Vec3>&) { return displacement(s); },
      [&](const std::vector<Vec3>& normals, double d, NormalVolumeCoordinates* binding) {
        binding->d = d;
        return normal_volume_point(control, normals, *binding);
      });
}

StatusOr<ReconstructedMesh> reconstruct_level(const TriangleMesh& control,
                                              const DisplacementImage& image, int level) {
  if (image.empty() || image.d_m.size() != static_cast<size_t>(image.width) * image.height) {
    return absl::InvalidArgumentError(
        "reconstruct: the displacement image is empty or inconsistent");
  }
  return subdivide_displaced(
      control, level, [&image](const ControlSample& s) { return sample_bilinear(image, s.uv); });
}

StatusOr<ReconstructedMesh> reconstruct_level_vector(const TriangleMesh& control,
                                                     const VectorDisplacementImage& image,
                                                     int level) {
  if (image.empty() || image.tbn_m.size() != 3 * static_cast<size_t>(image.width) * image.height) {
    return absl::InvalidArgumentError(
        "reconstruct: the vector displacement image is empty or inconsistent");
  }
  // Offsets are averaged in world coordinates: at a seam the two faces' frames differ, the
  // point they give does not.
  return subdivide<Vec3>(
      control, level,
      [&](const ControlSample& s, const std::vector<Vec3>& normals) {
        const ControlFrame f = control_frame(control, normals, s.face, s.a, s.b);
        const Vec3 o = sample_bilinear(image, s.uv);
        return o.x * f.t + o.y * f.b + o.z * s.nc;
      },
      [&](const std::vector<Vec3>& normals, Vec3 offset, NormalVolumeCoordinates* binding) {
        Vec3 pc, nc;
        control_point_and_normal(control, normals, binding->face, binding->a, binding->b, &pc, &nc);
        const double len = norm(nc);
        binding->d = len > 1e-20 ? dot(offset, nc) / (len * len) : 0;  // the part along nc
        return pc + offset;
      });
}

}  // namespace scanrig
