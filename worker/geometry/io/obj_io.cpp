#include "io/obj_io.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "absl/strings/str_cat.h"
#include "io/parse_util.h"

namespace scanrig {
namespace {

using io_internal::av;
using io_internal::is_space;
using io_internal::parse_double;
using io_internal::parse_int;

// Splits one line into whitespace-separated tokens (no allocation beyond the reused vector).
void split(std::string_view line, std::vector<std::string_view>& out) {
  out.clear();
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    const size_t s = i;
    while (i < line.size() && !is_space(line[i])) ++i;
    if (i > s) out.push_back(line.substr(s, i - s));
  }
}

// OBJ index (1-based, or negative = relative to the current count) to 0-based, or -1.
int64_t resolve(int64_t idx, int64_t count) {
  if (idx > 0 && idx <= count) return idx - 1;
  if (idx < 0 && -idx <= count) return count + idx;
  return -1;
}

}  // namespace

StatusOr<TriangleMesh> read_obj(std::string_view bytes, const IoLimits& limits) {
  SCANRIG_RETURN_IF_ERROR(limits.validate());
  if (bytes.empty()) return absl::InvalidArgumentError("OBJ input is empty");
  if (static_cast<int64_t>(bytes.size()) > limits.max_file_bytes) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "OBJ input is ", bytes.size(), " bytes, more than the limit of ", limits.max_file_bytes));
  }
  TriangleMesh m;
  std::vector<Vec3> vn;
  std::vector<Vec3> colors;  // 0..1, only if every v line has them
  bool colors_ok = true;
  // Per triangle corner: normal index (or -1).
  std::vector<std::array<int32_t, 3>> corner_normals;
  int64_t faces_with_uv = 0, faces_without_uv = 0, faces_with_n = 0, faces_without_n = 0;
  int64_t dropped = 0;
  std::vector<std::string_view> tok;
  std::vector<std::array<int64_t, 3>> poly;  // (v, vt, vn) per corner, resolved, -1 = absent
  int64_t line_no = 0;
  size_t pos = 0;
  auto error = [&](std::string_view what) {
    return absl::InvalidArgumentError(absl::StrCat("OBJ line ", line_no, ": ", av(what)));
  };
  while (pos < bytes.size()) {
    size_t nl = bytes.find('\n', pos);
    if (nl == std::string_view::npos) nl = bytes.size();
    std::string_view line = bytes.substr(pos, nl - pos);
    pos = nl + 1;
    ++line_no;
    if (const size_t hash = line.find('#'); hash != std::string_view::npos)
      line = line.substr(0, hash);
    split(line, tok);
    if (tok.empty()) continue;
    const std::string_view key = tok[0];
    if (key == "v") {
      if (tok.size() != 4 && tok.size() != 5 && tok.size() != 7) {
        return error(absl::StrCat("a vertex needs 3 coordinates (optionally w or r g b), got ",
                                  tok.size() - 1, " values"));
      }
      Vec3 p;
      if (!parse_double(tok[1], &p.x) || !parse_double(tok[2], &p.y) ||
          !parse_double(tok[3], &p.z)) {
        return error("malformed vertex coordinate");
      }
      if (!is_finite(p)) return error("vertex coordinate is not finite");
      if (m.vertex_count() >= limits.geometry.max_vertices) {
        return absl::ResourceExhaustedError(absl::StrCat(
            "OBJ has more than the limit of ", limits.geometry.max_vertices, " vertices"));
      }
      m.positions.push_back(p);
      if (tok.size() == 7) {
        Vec3 c;
        if (!parse_double(tok[4], &c.x) || !parse_double(tok[5], &c.y) ||
            !parse_double(tok[6], &c.z)) {
          return error("malformed vertex colour");
        }
        colors.push_back(c);
      } else {
        colors_ok = false;
      }
    } else if (key == "vt") {
      if (tok.size() < 2 || tok.size() > 4) return error("a texture coordinate needs u [v [w]]");
      Vec2 uv;
      if (!parse_double(tok[1], &uv.x) || (tok.size() > 2 && !parse_double(tok[2], &uv.y))) {
        return error("malformed texture coordinate");
      }
      if (!std::isfinite(uv.x) || !std::isfinite(uv.y))
        return error("texture coordinate is not finite");
      if (static_cast<int64_t>(m.uvs.size()) >= 3 * limits.geometry.max_faces) {
        return absl::ResourceExhaustedError(
            "OBJ has more texture coordinates than 3 per face allowed");
      }
      m.uvs.push_back(uv);
    } else if (key == "vn") {
      if (tok.size() != 4) return error("a normal needs 3 components");
      Vec3 n;
      if (!parse_double(tok[1], &n.x) || !parse_double(tok[2], &n.y) ||
          !parse_double(tok[3], &n.z)) {
        return error("malformed normal");
      }
      if (!is_finite(n)) return error("normal is not finite");
      if (static_cast<int64_t>(vn.size()) >= 3 * limits.geometry.max_faces) {
        return absl::ResourceExhaustedError("OBJ has more normals than 3 per face allowed");
      }
      vn.push_back(n);
    } else if (key == "f") {
      const int64_t n = static_cast<int64_t>(tok.size()) - 1;
      if (n < 3) return error(absl::StrCat("a face needs at least 3 corners, got ", n));
      if (n > limits.max_polygon_vertices) {
        return error(absl::StrCat("a face has ", n, " corners, more than the limit of ",
                                  limits.max_polygon_vertices));
      }
      poly.assign(n, {-1, -1, -1});
      bool has_uv = false, has_n = false;
      for (int64_t c = 0; c < n; ++c) {
        std::string_view t = tok[c + 1];
        std::string_view parts[3];
        int np = 0;
        size_t s = 0;
        for (size_t i = 0; i <= t.size(); ++i) {
          if (i == t.size() || t[i] == '/') {
            if (np == 3) return error(absl::StrCat("malformed face corner '", av(t), "'"));
            parts[np++] = t.substr(s, i - s);
            s = i + 1;
          }
        }
        const int64_t counts[3] = {m.vertex_count(), static_cast<int64_t>(m.uvs.size()),
                                   static_cast<int64_t>(vn.size())};
        const char* names[3] = {"vertex", "texture coordinate", "normal"};
        for (int k = 0; k < np; ++k) {
          if (parts[k].empty()) {
            if (k == 0) return error(absl::StrCat("face corner '", av(t), "' has no vertex index"));
            continue;
          }
          int64_t idx = 0;
          if (!parse_int(parts[k], &idx)) {
            return error(absl::StrCat("malformed index in face corner '", av(t), "'"));
          }
          const int64_t r = resolve(idx, counts[k]);
          if (r < 0) {
            return error(absl::StrCat("face refers to ", names[k], " ", idx, " but only ",
                                      counts[k], " are defined before it"));
          }
          poly[c][k] = r;
        }
        if (c == 0) {
          has_uv = poly[0][1] >= 0;
          has_n = poly[0][2] >= 0;
        } else if ((poly[c][1] >= 0) != has_uv || (poly[c][2] >= 0) != has_n) {
          return error("face mixes corners with and without texture coordinates or normals");
        }
      }
      (has_uv ? faces_with_uv : faces_without_uv) += 1;
      (has_n ? faces_with_n : faces_without_n) += 1;
      for (int64_t j = 1; j + 1 < n; ++j) {
        const int64_t c[3] = {0, j, j + 1};
        const Face t{static_cast<int32_t>(poly[c[0]][0]), static_cast<int32_t>(poly[c[1]][0]),
                     static_cast<int32_t>(poly[c[2]][0])};
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
          ++dropped;
          continue;
        }
        if (m.face_count() >= limits.geometry.max_faces) {
          return absl::ResourceExhaustedError(absl::StrCat(
              "OBJ has more than the limit of ", limits.geometry.max_faces, " triangles"));
        }
        m.faces.push_back(t);
        m.uv_faces.push_back({static_cast<int32_t>(poly[c[0]][1]),
                              static_cast<int32_t>(poly[c[1]][1]),
                              static_cast<int32_t>(poly[c[2]][1])});
        corner_normals.push_back({static_cast<int32_t>(poly[c[0]][2]),
                                  static_cast<int32_t>(poly[c[1]][2]),
                                  static_cast<int32_t>(poly[c[2]][2])});
      }
    }
    // Anything else (o, g, s, usemtl, mtllib, l, p, ...) carries nothing the pipeline uses.
  }
  if (m.positions.empty()) return absl::InvalidArgumentError("OBJ has no vertices");
  if (m.faces.empty()) return absl::InvalidArgumentError("OBJ has no (non-degenerate) faces");
  if (dropped > 0) spdlog::warn("OBJ: dropped {} triangle(s) that repeat a vertex", dropped);
  if (faces_without_uv > 0 || m.uvs.empty()) {
    if (faces_with_uv > 0) {
      spdlog::warn("OBJ: {} faces have texture coordinates and {} do not; UVs dropped",
                   faces_with_uv, faces_without_uv);
    }
    m.uvs.clear();
    m.uv_faces.clear();
  }
  if (faces_without_n == 0 && !vn.empty()) {
    m.normals.assign(m.positions.size(), Vec3{});
    for (size_t f = 0; f < m.faces.size(); ++f) {
      for (int k = 0; k < 3; ++k) m.normals[m.faces[f][k]] += vn[corner_normals[f][k]];
    }
    for (Vec3& n : m.normals) n = normalized(n);
  } else if (faces_with_n > 0) {
    spdlog::warn("OBJ: {} faces have normals and {} do not; normals dropped", faces_with_n,
                 faces_without_n);
  }
  if (colors_ok && colors.size() == m.positions.size()) {
    m.colors.resize(colors.size());
    for (size_t i = 0; i < colors.size(); ++i) {
      auto c8 = [](double v) {
        return static_cast<uint8_t>(
            std::clamp(std::round((std::isfinite(v) ? v : 0) * 255.0), 0.0, 255.0));
      };
      m.colors[i] = {c8(colors[i].x), c8(colors[i].y), c8(colors[i].z), 255};
    }
  }
  SCANRIG_RETURN_IF_ERROR(annotate(validate_mesh(m, limits.geometry), "OBJ"));
  return m;
}

StatusOr<std::string> write_obj(const TriangleMesh& mesh, const ObjWriteSettings& settings) {
  if (mesh.positions.empty() || mesh.faces.empty()) {
    return absl::InvalidArgumentError("cannot write an OBJ without vertices and faces");
  }
  SCANRIG_RETURN_IF_ERROR(validate_mesh(mesh));
  std::string out;
  out.reserve(mesh.positions.size() * 40 + mesh.faces.size() * 30);
  auto it = std::back_inserter(out);
  out += "# written by scanrig\n";
  auto triple = [&](const char* key, Vec3 v) {
    if (settings.double_precision) {
      fmt::format_to(it, "{} {} {} {}\n", key, v.x, v.y, v.z);
    } else {
      fmt::format_to(it, "{} {} {} {}\n", key, static_cast<float>(v.x), static_cast<float>(v.y),
                     static_cast<float>(v.z));
    }
  };
  for (const Vec3& p : mesh.positions) triple("v", p);
  for (const Vec2& uv : mesh.uvs) {
    if (settings.double_precision) {
      fmt::format_to(it, "vt {} {}\n", uv.x, uv.y);
    } else {
      fmt::format_to(it, "vt {} {}\n", static_cast<float>(uv.x), static_cast<float>(uv.y));
    }
  }
  for (const Vec3& n : mesh.normals) triple("vn", n);
  const bool uv = mesh.has_uvs(), nrm = mesh.has_normals();
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    out += 'f';
    for (int k = 0; k < 3; ++k) {
      const int32_t v = mesh.faces[f][k] + 1;
      if (uv && nrm) {
        fmt::format_to(it, " {}/{}/{}", v, mesh.uv_faces[f][k] + 1, v);
      } else if (uv) {
        fmt::format_to(it, " {}/{}", v, mesh.uv_faces[f][k] + 1);
      } else if (nrm) {
        fmt::format_to(it, " {}//{}", v, v);
      } else {
        fmt::format_to(it, " {}", v);
      }
    }
    out += '\n';
  }
  return out;
}

}  // namespace scanrig
