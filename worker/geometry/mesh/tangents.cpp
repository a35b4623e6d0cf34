#include "mesh/tangents.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

#include "absl/strings/str_cat.h"

namespace scanrig {
namespace {

Vec3 orthogonal_unit(Vec3 n) {
  const Vec3 a = std::abs(n.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
  return normalized(a - dot(a, n) * n);
}

// v projected onto the plane orthogonal to unit n, normalised; zero if (nearly) parallel.
Vec3 project_unit(Vec3 v, Vec3 n) {
  const Vec3 p = v - dot(v, n) * n;
  const double len = norm(p);
  return len > 1e-20 ? p / len : Vec3{};
}

}  // namespace

StatusOr<CornerTangents> corner_tangents(const TriangleMesh& mesh,
                                         const std::vector<Vec3>& normals) {
  const size_t nf = mesh.faces.size();
  if (mesh.uv_faces.size() != nf || nf == 0) {
    return absl::InvalidArgumentError("tangents need a mesh with faces and a UV chart");
  }
  if (normals.size() != mesh.positions.size()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "tangents need one normal per vertex: ", normals.size(), " for ", mesh.positions.size()));
  }
  struct Sum {
    Vec3 t, b;
    int positive = 0, negative = 0;
  };
  std::map<std::pair<int32_t, int32_t>, int32_t> vertex_of;  // (position, uv) -> frame
  std::vector<Sum> sums;
  std::vector<int32_t> corner_vertex(3 * nf);
  for (size_t f = 0; f < nf; ++f) {
    const Face& pf = mesh.faces[f];
    const Face& uf = mesh.uv_faces[f];
    for (int k = 0; k < 3; ++k) {
      if (pf[k] < 0 || pf[k] >= mesh.vertex_count() || uf[k] < 0 ||
          uf[k] >= static_cast<int32_t>(mesh.uvs.size())) {
        return absl::InvalidArgumentError(absl::StrCat("face ", f, " has an index out of range"));
      }
      const auto [it, inserted] =
          vertex_of.try_emplace({pf[k], uf[k]}, static_cast<int32_t>(sums.size()));
      if (inserted) sums.emplace_back();
      corner_vertex[3 * f + k] = it->second;
    }
    const Vec3 p0 = mesh.positions[pf[0]], e1 = mesh.positions[pf[1]] - p0,
               e2 = mesh.positions[pf[2]] - p0;
    const Vec2 w0 = mesh.uvs[uf[0]], d1 = mesh.uvs[uf[1]] - w0, d2 = mesh.uvs[uf[2]] - w0;
    const double det = d1.x * d2.y - d2.x * d1.y;
    if (!(std::abs(det) > 1e-300)) continue;  // degenerate in the chart
    // [e1 e2] = [T B] [d1 d2]: T = dP/du, B = dP/dv.
    const Vec3 t = (d2.y * e1 - d1.y * e2) / det;
    const Vec3 b = (d1.x * e2 - d2.x * e1) / det;
    const bool positive = det > 0;
    for (int k = 0; k < 3; ++k) {
      const Vec3 a = mesh.positions[pf[(k + 1) % 3]] - mesh.positions[pf[k]];
      const Vec3 c = mesh.positions[pf[(k + 2) % 3]] - mesh.positions[pf[k]];
      const double la = norm(a), lc = norm(c);
      if (la == 0 || lc == 0) continue;
      const double angle = std::acos(std::clamp(dot(a, c) / (la * lc), -1.0, 1.0));
      const Vec3 n = normals[pf[k]];
      Sum& s = sums[corner_vertex[3 * f + k]];
      s.t += angle * project_unit(t, n);
      s.b += angle * project_unit(b, n);
      (positive ? s.positive : s.negative) += 1;
    }
  }
  std::vector<Tangent> frames(sums.size());
  CornerTangents out;
  for (const auto& [key, v] : vertex_of) {
    const Vec3 n = normals[key.first];
    const Sum& s = sums[v];
    Vec3 t = project_unit(s.t, n);
    if (squared_norm(t) == 0) {
      t = orthogonal_unit(n);
      ++out.degenerate_vertices;
    }
    frames[v].direction = t;
    frames[v].handedness = dot(cross(n, t), s.b) < 0 ? -1.0 : 1.0;
    if (s.positive > 0 && s.negative > 0) ++out.mixed_handedness_vertices;
  }
  out.tangents.resize(3 * nf);
  for (size_t c = 0; c < 3 * nf; ++c) out.tangents[c] = frames[corner_vertex[c]];
  return out;
}

}  // namespace scanrig
