#include "io/ply_io.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <optional>
#include <vector>

#include "absl/strings/str_cat.h"
#include "io/parse_util.h"

namespace scanrig {
namespace {

using io_internal::av;
using io_internal::parse_double;
using io_internal::parse_int;
using io_internal::Tokenizer;

enum class PlyType : uint8_t {
  kInt8,
  kUint8,
  kInt16,
  kUint16,
  kInt32,
  kUint32,
  kFloat32,
  kFloat64
};
enum class PlyFormat { kAscii, kBinaryLittle, kBinaryBig };

std::optional<PlyType> type_from_name(std::string_view n) {
  if (n == "char" || n == "int8") return PlyType::kInt8;
  if (n == "uchar" || n == "uint8") return PlyType::kUint8;
  if (n == "short" || n == "int16") return PlyType::kInt16;
  if (n == "ushort" || n == "uint16") return PlyType::kUint16;
  if (n == "int" || n == "int32") return PlyType::kInt32;
  if (n == "uint" || n == "uint32") return PlyType::kUint32;
  if (n == "float" || n == "float32") return PlyType::kFloat32;
  if (n == "double" || n == "float64") return PlyType::kFloat64;
  return std::nullopt;
}

int type_size(PlyType t) {
  switch (t) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 1;
}

bool is_float(PlyType t) { return t == PlyType::kFloat32 || t == PlyType::kFloat64; }

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;
};

struct PlyElement {
  std::string name;
  int64_t count = 0;
  std::vector<PlyProperty> properties;
};

struct PlyHeader {
  PlyFormat format = PlyFormat::kAscii;
  std::vector<PlyElement> elements;
  size_t body_offset = 0;  // first byte after "end_header\n"
  int64_t body_first_line = 1;
};

StatusOr<PlyHeader> parse_header(std::string_view bytes) {
  PlyHeader h;
  size_t pos = 0;
  int64_t line_no = 0;
  bool saw_format = false;
  auto error = [&](std::string_view what) {
    return absl::InvalidArgumentError(absl::StrCat("PLY header line ", line_no, ": ", av(what)));
  };
  while (true) {
    if (pos >= bytes.size()) {
      return absl::InvalidArgumentError("PLY header has no end_header line (truncated file?)");
    }
    const size_t nl = bytes.find('\n', pos);
    if (nl == std::string_view::npos) {
      return absl::InvalidArgumentError("PLY header has no end_header line (truncated file?)");
    }
    std::string_view line = bytes.substr(pos, nl - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos = nl + 1;
    ++line_no;
    Tokenizer tok(line.data(), line.data() + line.size());
    const std::string_view key = tok.next();
    if (line_no == 1) {
      if (key != "ply" || !tok.next().empty()) {
        return absl::InvalidArgumentError("not a PLY file: the first line is not 'ply'");
      }
      continue;
    }
    if (key.empty() || key == "comment" || key == "obj_info") continue;
    if (key == "format") {
      const std::string_view f = tok.next();
      if (f == "ascii") {
        h.format = PlyFormat::kAscii;
      } else if (f == "binary_little_endian") {
        h.format = PlyFormat::kBinaryLittle;
      } else if (f == "binary_big_endian") {
        h.format = PlyFormat::kBinaryBig;
      } else {
        return error(absl::StrCat("unknown format '", av(f), "'"));
      }
      saw_format = true;
    } else if (key == "element") {
      PlyElement e;
      e.name = std::string(tok.next());
      if (!parse_int(tok.next(), &e.count) || e.count < 0) {
        return error(absl::StrCat("element '", e.name, "' has no valid count"));
      }
      h.elements.push_back(std::move(e));
    } else if (key == "property") {
      if (h.elements.empty()) return error("property before any element");
      PlyProperty p;
      std::string_view t = tok.next();
      if (t == "list") {
        p.is_list = true;
        const auto ct = type_from_name(tok.next());
        const auto it = type_from_name(tok.next());
        if (!ct || !it) return error("list property with an unknown type");
        if (is_float(*ct)) return error("list property with a floating-point count type");
        p.count_type = *ct;
        p.type = *it;
      } else {
        const auto st = type_from_name(t);
        if (!st) return error(absl::StrCat("unknown property type '", av(t), "'"));
        p.type = *st;
      }
      p.name = std::string(tok.next());
      if (p.name.empty()) return error("property without a name");
      h.elements.back().properties.push_back(std::move(p));
    } else if (key == "end_header") {
      break;
    } else {
      return error(absl::StrCat("unknown keyword '", av(key), "'"));
    }
  }
  if (!saw_format) return absl::InvalidArgumentError("PLY header has no format line");
  h.body_offset = pos;
  h.body_first_line = line_no + 1;
  return h;
}

template <typename T>
T load_le(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

// A value of type t at p, in the machine's byte order.
double load_value(PlyType t, const char* p) {
  switch (t) {
    case PlyType::kInt8:
      return load_le<int8_t>(p);
    case PlyType::kUint8:
      return load_le<uint8_t>(p);
    case PlyType::kInt16:
      return load_le<int16_t>(p);
    case PlyType::kUint16:
      return load_le<uint16_t>(p);
    case PlyType::kInt32:
      return load_le<int32_t>(p);
    case PlyType::kUint32:
      return load_le<uint32_t>(p);
    case PlyType::kFloat32:
      return load_le<float>(p);
    case PlyType::kFloat64:
      return load_le<double>(p);
  }
  return 0;
}

// Sources of values: binary (fixed-size, optional byte swap) and ASCII (tokens).
class BinarySource {
 public:
  BinarySource(const char* p, const char* end, bool swap) : p_(p), end_(end), swap_(swap) {}
  bool read(PlyType t, double* out) {
    const int n = type_size(t);
    if (end_ - p_ < n) return false;
    unsigned char b[8];
    std::memcpy(b, p_, n);
    if (swap_) std::reverse(b, b + n);
    p_ += n;
    *out = load_value(t, reinterpret_cast<const char*>(b));
    return true;
  }
  bool read_int(PlyType t, int64_t* out) {
    double v = 0;
    if (!read(t, &v)) return false;
    // Integer types are exact in a double; a float-typed index must be integral.
    if (!(std::abs(v) < 9e15) || v != std::floor(v)) return false;
    *out = static_cast<int64_t>(v);
    return true;
  }
  const char* position() const { return p_; }
  std::string where() const { return ""; }

 private:
  const char* p_;
  const char* end_;
  bool swap_;
};

class AsciiSource {
 public:
  AsciiSource(const char* p, const char* end, int64_t line) : tok_(p, end, line) {}
  bool read(PlyType t, double* out) {
    const std::string_view s = tok_.next();
    if (t == PlyType::kFloat32) {
      // Parse as float: "0.1" declared float is the float nearest 0.1, as in a binary file.
      float f = 0;
      if (!io_internal::parse_float(s, &f)) return false;
      *out = f;
      return true;
    }
    if (is_float(t)) return parse_double(s, out);
    int64_t i = 0;
    if (!parse_int(s, &i)) return false;
    *out = static_cast<double>(i);
    return true;
  }
  bool read_int(PlyType t, int64_t* out) {
    if (is_float(t)) {
      double v = 0;
      if (!read(t, &v) || !(std::abs(v) < 9e15) || v != std::floor(v)) return false;
      *out = static_cast<int64_t>(v);
      return true;
    }
    return parse_int(tok_.next(), out);
  }
  std::string where() const { return absl::StrCat(" (line ", tok_.line(), ")"); }

 private:
  Tokenizer tok_;
};

enum class Role : uint8_t { kSkip, kX, kY, kZ, kNx, kNy, kNz, kR, kG, kB, kA, kScalar };

struct VertexLayout {
  std::vector<Role> roles;       // per vertex property
  std::vector<int> scalar_slot;  // per property: index into scalar names, or -1
  std::vector<std::string> scalar_names;
  bool has_normals = false, has_colors = false, has_alpha = false;
};

StatusOr<VertexLayout> vertex_layout(const PlyElement& e) {
  VertexLayout l;
  int xyz = 0, nxyz = 0, rgb = 0;
  for (const PlyProperty& p : e.properties) {
    Role r = Role::kSkip;
    int slot = -1;
    if (p.is_list) {
      r = Role::kSkip;
    } else if (p.name == "x") {
      r = Role::kX, ++xyz;
    } else if (p.name == "y") {
      r = Role::kY, ++xyz;
    } else if (p.name == "z") {
      r = Role::kZ, ++xyz;
    } else if (p.name == "nx") {
      r = Role::kNx, ++nxyz;
    } else if (p.name == "ny") {
      r = Role::kNy, ++nxyz;
    } else if (p.name == "nz") {
      r = Role::kNz, ++nxyz;
    } else if (p.name == "red" || p.name == "r") {
      r = Role::kR, ++rgb;
    } else if (p.name == "green" || p.name == "g") {
      r = Role::kG, ++rgb;
    } else if (p.name == "blue" || p.name == "b") {
      r = Role::kB, ++rgb;
    } else if (p.name == "alpha" || p.name == "a") {
      r = Role::kA, l.has_alpha = true;
    } else if (is_float(p.type)) {
      r = Role::kScalar;
      if (std::find(l.scalar_names.begin(), l.scalar_names.end(), p.name) != l.scalar_names.end()) {
        return absl::InvalidArgumentError(
            absl::StrCat("PLY vertex property '", p.name, "' appears twice"));
      }
      slot = static_cast<int>(l.scalar_names.size());
      l.scalar_names.push_back(p.name);
    }
    l.roles.push_back(r);
    l.scalar_slot.push_back(slot);
  }
  if (xyz != 3) {
    return absl::InvalidArgumentError("PLY vertex element lacks one of x, y, z (or repeats one)");
  }
  if (nxyz != 0 && nxyz != 3) {
    return absl::InvalidArgumentError("PLY vertex element has some but not all of nx, ny, nz");
  }
  if (rgb != 0 && rgb != 3) {
    return absl::InvalidArgumentError(
        "PLY vertex element has some but not all of red, green, blue");
  }
  l.has_normals = nxyz == 3;
  l.has_colors = rgb == 3;
  return l;
}

uint8_t to_color(double v, PlyType t) {
  if (is_float(t)) v *= 255.0;
  if (!(v > 0)) return 0;  // also NaN
  return static_cast<uint8_t>(std::min(255.0, std::round(v)));
}

// Stores value v of vertex i's property k (of type t) where its role says.
void store_vertex_value(const VertexLayout& layout, size_t k, PlyType t, double v, int64_t i,
                        TriangleMesh& m, const std::vector<std::vector<double>*>& scalars) {
  const Role role = layout.roles[k];
  if (role >= Role::kX && role <= Role::kZ) {
    m.positions[i][static_cast<int>(role) - static_cast<int>(Role::kX)] = v;
  } else if (role >= Role::kNx && role <= Role::kNz) {
    m.normals[i][static_cast<int>(role) - static_cast<int>(Role::kNx)] = v;
  } else if (role >= Role::kR && role <= Role::kA) {
    if (!layout.has_colors) return;
    Rgba8& c = m.colors[i];
    uint8_t* channel[] = {&c.r, &c.g, &c.b, &c.a};
    *channel[static_cast<int>(role) - static_cast<int>(Role::kR)] = to_color(v, t);
  } else if (role == Role::kScalar) {
    (*scalars[layout.scalar_slot[k]])[i] = v;
  }
}

// The mesh's per-vertex arrays for `count` vertices of `layout`; the scalar arrays in the
// layout's slot order.
std::vector<std::vector<double>*> size_vertex_arrays(const VertexLayout& layout, int64_t count,
                                                     TriangleMesh& m) {
  m.positions.resize(count);
  if (layout.has_normals) m.normals.resize(count);
  if (layout.has_colors) m.colors.resize(count);
  std::vector<std::vector<double>*> scalars;
  for (const std::string& name : layout.scalar_names) {
    auto& v = m.scalars[name];
    v.resize(count);
    scalars.push_back(&v);
  }
  return scalars;
}

void warn_dropped(int64_t dropped) {
  if (dropped > 0) {
    spdlog::warn("PLY: dropped {} triangle(s) that repeat a vertex index", dropped);
  }
}

// Smallest number of bytes (binary) or tokens (ASCII) one record of `e` can take.
int64_t min_record_units(const PlyElement& e, bool binary, bool is_face_element) {
  int64_t n = 0;
  for (const PlyProperty& p : e.properties) {
    if (p.is_list) {
      const bool vertex_list =
          is_face_element && (p.name == "vertex_indices" || p.name == "vertex_index");
      const int64_t min_items = vertex_list ? 3 : 0;
      n += binary ? type_size(p.count_type) + min_items * type_size(p.type) : 1 + min_items;
    } else {
      n += binary ? type_size(p.type) : 1;
    }
  }
  return n;
}

template <typename Source>
Status parse_body(Source& src, const PlyHeader& h, const IoLimits& limits, Scan& scan) {
  TriangleMesh& m = scan.mesh;
  int64_t dropped = 0;
  bool saw_vertices = false;
  for (const PlyElement& e : h.elements) {
    const bool is_vertex = e.name == "vertex";
    const bool is_face = e.name == "face";
    if (is_vertex) {
      if (saw_vertices) return absl::InvalidArgumentError("PLY has two vertex elements");
      saw_vertices = true;
      SCANRIG_ASSIGN_OR_RETURN(const VertexLayout layout, vertex_layout(e));
      const std::vector<std::vector<double>*> scalars = size_vertex_arrays(layout, e.count, m);
      for (int64_t i = 0; i < e.count; ++i) {
        for (size_t k = 0; k < e.properties.size(); ++k) {
          const PlyProperty& p = e.properties[k];
          if (p.is_list) {
            int64_t n = 0;
            if (!src.read_int(p.count_type, &n) || n < 0 || n > 1'000'000) {
              return absl::InvalidArgumentError(absl::StrCat(
                  "PLY vertex ", i, ": bad or truncated list '", p.name, "'", src.where()));
            }
            double skip = 0;
            for (int64_t j = 0; j < n; ++j) {
              if (!src.read(p.type, &skip)) {
                return absl::InvalidArgumentError(
                    absl::StrCat("PLY vertex ", i, ": truncated list '", p.name, "'", src.where()));
              }
            }
            continue;
          }
          double v = 0;
          if (!src.read(p.type, &v)) {
            return absl::InvalidArgumentError(absl::StrCat("PLY vertex ", i, " of ", e.count,
                                                           ": missing or malformed '", p.name,
                                                           "' (truncated file?)", src.where()));
          }
          store_vertex_value(layout, k, p.type, v, i, m, scalars);
        }
      }
      continue;
    }
    // Faces (or an element to skip).
    int list_index = -1;
    if (is_face) {
      if (!saw_vertices) {
        return absl::InvalidArgumentError("PLY face element comes before the vertex element");
      }
      for (size_t k = 0; k < e.properties.size(); ++k) {
        const PlyProperty& p = e.properties[k];
        if (p.is_list && (p.name == "vertex_indices" || p.name == "vertex_index")) {
          list_index = static_cast<int>(k);
        }
      }
      if (list_index < 0 && e.count > 0) {
        return absl::InvalidArgumentError(
            "PLY face element has no vertex_indices (or vertex_index) list");
      }
      m.faces.reserve(e.count);
    }
    const int64_t nv = m.vertex_count();
    std::vector<int64_t> poly;
    for (int64_t i = 0; i < e.count; ++i) {
      for (size_t k = 0; k < e.properties.size(); ++k) {
        const PlyProperty& p = e.properties[k];
        if (!p.is_list) {
          double skip = 0;
          if (!src.read(p.type, &skip)) {
            return absl::InvalidArgumentError(absl::StrCat("PLY ", e.name, " ", i, " of ", e.count,
                                                           ": missing '", p.name,
                                                           "' (truncated file?)", src.where()));
          }
          continue;
        }
        int64_t n = 0;
        const bool is_vertex_list = static_cast<int>(k) == list_index;
        const int64_t max_n = is_vertex_list ? limits.max_polygon_vertices : 1'000'000;
        if (!src.read_int(p.count_type, &n) || n < 0 || n > max_n) {
          return absl::InvalidArgumentError(
              absl::StrCat("PLY ", e.name, " ", i, ": list '", p.name, "' has a bad length (", n,
                           ", limit ", max_n, ") or the file is truncated", src.where()));
        }
        if (!is_vertex_list) {
          double skip = 0;
          for (int64_t j = 0; j < n; ++j) {
            if (!src.read(p.type, &skip)) {
              return absl::InvalidArgumentError(absl::StrCat(
                  "PLY ", e.name, " ", i, ": truncated list '", p.name, "'", src.where()));
            }
          }
          continue;
        }
        if (n < 3) {
          return absl::InvalidArgumentError(
              absl::StrCat("PLY face ", i, " has ", n, " vertices; a face needs at least 3"));
        }
        poly.resize(n);
        for (int64_t j = 0; j < n; ++j) {
          if (!src.read_int(p.type, &poly[j])) {
            return absl::InvalidArgumentError(absl::StrCat(
                "PLY face ", i, ": missing or non-integer vertex index (truncated file?)",
                src.where()));
          }
          if (poly[j] < 0 || poly[j] >= nv) {
            return absl::InvalidArgumentError(absl::StrCat("PLY face ", i, " refers to vertex ",
                                                           poly[j], " but there are ", nv,
                                                           " vertices", src.where()));
          }
        }
        for (int64_t j = 1; j + 1 < n; ++j) {
          const Face t{static_cast<int32_t>(poly[0]), static_cast<int32_t>(poly[j]),
                       static_cast<int32_t>(poly[j + 1])};
          if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
            ++dropped;
            continue;
          }
          if (m.face_count() >= limits.geometry.max_faces) {
            return absl::ResourceExhaustedError(
                absl::StrCat("PLY faces triangulate to more than the limit of ",
                             limits.geometry.max_faces, " triangles"));
          }
          m.faces.push_back(t);
        }
      }
    }
  }
  if (!saw_vertices) return absl::InvalidArgumentError("PLY has no vertex element");
  warn_dropped(dropped);
  return absl::OkStatus();
}

// The common binary layout (scanners, MeshLab, Blender, our own writer) in the machine's byte
// order: a vertex element of scalar properties (fixed-size records), then a face element whose
// one property is the vertex_indices list with a one-byte count and 32-bit indices. Read by
// offsets, with one bounds check per face instead of one per value (3x faster on a 140k-face
// scan). Anything else, and anything wrong, is left to parse_body, which also words the error:
// returns false then, and `scan` is to be discarded.
bool parse_common_binary(const char* begin, const char* end, const PlyHeader& h,
                         const IoLimits& limits, Scan& scan) {
  if (h.elements.size() != 2 || h.elements[0].name != "vertex" || h.elements[1].name != "face")
    return false;
  const PlyElement& ve = h.elements[0];
  const PlyElement& fe = h.elements[1];
  if (fe.properties.size() != 1) return false;
  const PlyProperty& list = fe.properties[0];
  if (!list.is_list || (list.name != "vertex_indices" && list.name != "vertex_index") ||
      (list.count_type != PlyType::kUint8 && list.count_type != PlyType::kInt8) ||
      (list.type != PlyType::kInt32 && list.type != PlyType::kUint32))
    return false;
  std::vector<size_t> offset;
  size_t stride = 0;
  for (const PlyProperty& p : ve.properties) {
    if (p.is_list) return false;
    offset.push_back(stride);
    stride += static_cast<size_t>(type_size(p.type));
  }
  const StatusOr<VertexLayout> layout = vertex_layout(ve);
  if (!layout.ok()) return false;
  if (static_cast<size_t>(end - begin) / std::max<size_t>(stride, 1) <
      static_cast<size_t>(ve.count))
    return false;
  TriangleMesh& m = scan.mesh;
  const std::vector<std::vector<double>*> scalars = size_vertex_arrays(*layout, ve.count, m);
  const char* p = begin;
  for (int64_t i = 0; i < ve.count; ++i, p += stride)
    for (size_t k = 0; k < offset.size(); ++k) {
      const PlyType t = ve.properties[k].type;
      store_vertex_value(*layout, k, t, load_value(t, p + offset[k]), i, m, scalars);
    }
  const int64_t nv = ve.count;
  const bool signed_count = list.count_type == PlyType::kInt8;
  const bool signed_index = list.type == PlyType::kInt32;
  m.faces.reserve(static_cast<size_t>(fe.count));
  int64_t dropped = 0;
  int64_t poly[256];
  for (int64_t f = 0; f < fe.count; ++f) {
    if (p >= end) return false;
    const int64_t n = signed_count ? int64_t{load_le<int8_t>(p)} : int64_t{load_le<uint8_t>(p)};
    ++p;
    if (n < 3 || n > limits.max_polygon_vertices || end - p < 4 * n) return false;
    for (int64_t j = 0; j < n; ++j, p += 4) {
      poly[j] = signed_index ? int64_t{load_le<int32_t>(p)} : int64_t{load_le<uint32_t>(p)};
      if (poly[j] < 0 || poly[j] >= nv) return false;
    }
    for (int64_t j = 1; j + 1 < n; ++j) {
      const Face t{static_cast<int32_t>(poly[0]), static_cast<int32_t>(poly[j]),
                   static_cast<int32_t>(poly[j + 1])};
      if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
        ++dropped;
        continue;
      }
      if (m.face_count() >= limits.geometry.max_faces) return false;
      m.faces.push_back(t);
    }
  }
  warn_dropped(dropped);
  return true;
}

}  // namespace

StatusOr<Scan> read_ply(std::string_view bytes, const IoLimits& limits) {
  SCANRIG_RETURN_IF_ERROR(limits.validate());
  if (bytes.empty()) return absl::InvalidArgumentError("PLY input is empty");
  if (static_cast<int64_t>(bytes.size()) > limits.max_file_bytes) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "PLY input is ", bytes.size(), " bytes, more than the limit of ", limits.max_file_bytes));
  }
  SCANRIG_ASSIGN_OR_RETURN(const PlyHeader h, parse_header(bytes));
  const bool binary = h.format != PlyFormat::kAscii;
  const int64_t body = static_cast<int64_t>(bytes.size() - h.body_offset);
  // Counts against caps and against the bytes present, before any allocation.
  long double min_units = 0;
  for (const PlyElement& e : h.elements) {
    if (e.name == "vertex" && e.count > limits.geometry.max_vertices) {
      return absl::ResourceExhaustedError(absl::StrCat("PLY header claims ", e.count,
                                                       " vertices, more than the limit of ",
                                                       limits.geometry.max_vertices));
    }
    if (e.name == "face" && e.count > limits.geometry.max_faces) {
      return absl::ResourceExhaustedError(absl::StrCat("PLY header claims ", e.count,
                                                       " faces, more than the limit of ",
                                                       limits.geometry.max_faces));
    }
    min_units += static_cast<long double>(e.count) *
                 static_cast<long double>(min_record_units(e, binary, e.name == "face"));
  }
  // ASCII: every token is at least one character plus a separator (the last may lack it).
  const long double min_bytes = binary ? min_units : 2 * min_units - 1;
  if (min_bytes > static_cast<long double>(body)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "PLY header promises at least ", static_cast<double>(min_bytes), " bytes of data but ",
        body, " follow the header (truncated file, or counts in the header are wrong)"));
  }
  Scan scan;
  const char* begin = bytes.data() + h.body_offset;
  const char* end = bytes.data() + bytes.size();
  Status s;
  if (binary) {
    const bool swap =
        (h.format == PlyFormat::kBinaryBig) == (std::endian::native == std::endian::little);
    if (swap || !parse_common_binary(begin, end, h, limits, scan)) {
      scan = Scan{};
      BinarySource src(begin, end, swap);
      s = parse_body(src, h, limits, scan);
    }
  } else {
    AsciiSource src(begin, end, h.body_first_line);
    s = parse_body(src, h, limits, scan);
  }
  SCANRIG_RETURN_IF_ERROR(s);
  if (scan.mesh.faces.empty()) {
    scan.kind = Scan::Kind::kPointCloud;
    scan.cloud.positions = std::move(scan.mesh.positions);
    scan.cloud.normals = std::move(scan.mesh.normals);
    scan.cloud.colors = std::move(scan.mesh.colors);
    scan.mesh = TriangleMesh{};
    SCANRIG_RETURN_IF_ERROR(annotate(validate_point_cloud(scan.cloud, limits.geometry), "PLY"));
  } else {
    SCANRIG_RETURN_IF_ERROR(annotate(validate_mesh(scan.mesh, limits.geometry), "PLY"));
  }
  return scan;
}

namespace {

bool valid_ply_name(const std::string& s) {
  if (s.empty()) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-' || c == '.';
  });
}

template <typename T>
void put(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) std::reverse(b, b + sizeof(T));
  out.append(b, sizeof(T));
}

StatusOr<std::string> write_ply_impl(const std::vector<Vec3>& positions,
                                     const std::vector<Face>* faces,
                                     const std::vector<Vec3>& normals,
                                     const std::vector<Rgba8>& colors,
                                     const std::map<std::string, std::vector<double>>* scalars,
                                     const PlyWriteSettings& settings) {
  const size_t n = positions.size();
  if (n == 0) return absl::InvalidArgumentError("cannot write a PLY without vertices");
  if (!normals.empty() && normals.size() != n) {
    return absl::InvalidArgumentError("normal count differs from vertex count");
  }
  if (!colors.empty() && colors.size() != n) {
    return absl::InvalidArgumentError("colour count differs from vertex count");
  }
  if (scalars) {
    for (const auto& [name, v] : *scalars) {
      if (!valid_ply_name(name)) {
        return absl::InvalidArgumentError(
            absl::StrCat("scalar name '", name, "' is not a valid PLY property name"));
      }
      if (v.size() != n) {
        return absl::InvalidArgumentError(
            absl::StrCat("scalar '", name, "' has ", v.size(), " values for ", n, " vertices"));
      }
    }
  }
  const char* real = settings.double_precision ? "double" : "float";
  std::string out;
  fmt::format_to(std::back_inserter(out), "ply\nformat {} 1.0\ncomment written by scanrig\n",
                 settings.binary ? "binary_little_endian" : "ascii");
  fmt::format_to(std::back_inserter(out), "element vertex {}\n", n);
  for (const char* c : {"x", "y", "z"})
    fmt::format_to(std::back_inserter(out), "property {} {}\n", real, c);
  if (!normals.empty()) {
    for (const char* c : {"nx", "ny", "nz"})
      fmt::format_to(std::back_inserter(out), "property {} {}\n", real, c);
  }
  if (!colors.empty()) {
    out += "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\n";
  }
  if (scalars) {
    for (const auto& [name, v] : *scalars)
      fmt::format_to(std::back_inserter(out), "property {} {}\n", real, name);
  }
  if (faces) {
    fmt::format_to(std::back_inserter(out),
                   "element face {}\nproperty list uchar int vertex_indices\n", faces->size());
  }
  out += "end_header\n";
  const size_t per_vertex = (settings.double_precision ? 8 : 4) *
                                (3 + (normals.empty() ? 0 : 3) + (scalars ? scalars->size() : 0)) +
                            (colors.empty() ? 0 : 4);
  out.reserve(out.size() +
              (settings.binary ? 1 : 3) * (n * per_vertex + (faces ? faces->size() * 13 : 0)));
  auto real_out = [&](double v) {
    if (settings.binary) {
      if (settings.double_precision) {
        put(out, v);
      } else {
        put(out, static_cast<float>(v));
      }
    } else if (settings.double_precision) {
      fmt::format_to(std::back_inserter(out), "{} ", v);  // shortest round-trip form
    } else {
      fmt::format_to(std::back_inserter(out), "{} ", static_cast<float>(v));
    }
  };
  for (size_t i = 0; i < n; ++i) {
    real_out(positions[i].x);
    real_out(positions[i].y);
    real_out(positions[i].z);
    if (!normals.empty()) {
      real_out(normals[i].x);
      real_out(normals[i].y);
      real_out(normals[i].z);
    }
    if (!colors.empty()) {
      const Rgba8 c = colors[i];
      if (settings.binary) {
        out.push_back(static_cast<char>(c.r));
        out.push_back(static_cast<char>(c.g));
        out.push_back(static_cast<char>(c.b));
        out.push_back(static_cast<char>(c.a));
      } else {
        fmt::format_to(std::back_inserter(out), "{} {} {} {} ", c.r, c.g, c.b, c.a);
      }
    }
    if (scalars) {
      for (const auto& [name, v] : *scalars) real_out(v[i]);
    }
    if (!settings.binary) out.back() = '\n';
  }
  if (faces) {
    for (const Face& t : *faces) {
      if (settings.binary) {
        out.push_back(3);
        put(out, t[0]);
        put(out, t[1]);
        put(out, t[2]);
      } else {
        fmt::format_to(std::back_inserter(out), "3 {} {} {}\n", t[0], t[1], t[2]);
      }
    }
  }
  return out;
}

}  // namespace

StatusOr<std::string> write_ply(const TriangleMesh& mesh, const PlyWriteSettings& settings) {
  return write_ply_impl(mesh.positions, &mesh.faces, mesh.normals, mesh.colors, &mesh.scalars,
                        settings);
}

StatusOr<std::string> write_ply(const PointCloud& cloud, const PlyWriteSettings& settings) {
  return write_ply_impl(cloud.positions, nullptr, cloud.normals, cloud.colors, nullptr, settings);
}

}  // namespace scanrig
