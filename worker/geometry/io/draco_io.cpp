#include "io/draco_io.h"

#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>
#include <draco/point_cloud/point_cloud.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstring>
#include <exception>
#include <memory>
#include <new>
#include <vector>

#include "absl/strings/str_cat.h"
#include "io/draco_preamble.h"

namespace scanrig {
namespace {

Status from_draco(const draco::Status& s, const char* what) {
  if (s.ok()) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat(what, ": ", s.error_msg_string()));
}

Status check_bits(int bits, const char* name) {
  if (bits < 0 || bits > 30) {
    return absl::InvalidArgumentError(absl::StrCat(name, " is ", bits, "; must be 0 (none) to 30"));
  }
  return absl::OkStatus();
}

void configure(draco::Encoder& enc, const DracoEncodeSettings& s) {
  if (s.position_quantization_bits > 0) {
    enc.SetAttributeQuantization(draco::GeometryAttribute::POSITION, s.position_quantization_bits);
  }
  if (s.normal_quantization_bits > 0) {
    enc.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, s.normal_quantization_bits);
  }
  if (s.uv_quantization_bits > 0) {
    enc.SetAttributeQuantization(draco::GeometryAttribute::TEX_COORD, s.uv_quantization_bits);
  }
  const int speed = 10 - s.compression_level;
  enc.SetSpeedOptions(speed, speed);
}

// Adds an attribute with `num_values` values; identity-mapped or explicitly mapped later.
draco::PointAttribute* add_attribute(draco::PointCloud& pc, draco::GeometryAttribute::Type type,
                                     int components, draco::DataType dt, bool normalized,
                                     int64_t num_values, bool identity) {
  draco::GeometryAttribute ga;
  const int64_t elem = dt == draco::DT_UINT8 ? 1 : 4;
  ga.Init(type, nullptr, static_cast<uint8_t>(components), dt, normalized, elem * components, 0);
  const int id = pc.AddAttribute(ga, identity, static_cast<uint32_t>(num_values));
  return pc.attribute(id);
}

void set_vec3(draco::PointAttribute* a, int64_t i, Vec3 v) {
  const float f[3] = {static_cast<float>(v.x), static_cast<float>(v.y), static_cast<float>(v.z)};
  a->SetAttributeValue(draco::AttributeValueIndex(static_cast<uint32_t>(i)), f);
}

void set_color(draco::PointAttribute* a, int64_t i, Rgba8 c) {
  const uint8_t b[4] = {c.r, c.g, c.b, c.a};
  a->SetAttributeValue(draco::AttributeValueIndex(static_cast<uint32_t>(i)), b);
}

template <typename F>
StatusOr<std::string> guarded(F&& f, const char* what) {
  try {
    return f();
  } catch (const std::bad_alloc&) {
    return absl::ResourceExhaustedError(absl::StrCat(what, ": out of memory"));
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat(what, ": ", e.what()));
  }
}

// ---- Header inspection ------------------------------------------------------------------

class ByteReader {
 public:
  explicit ByteReader(std::string_view b) : b_(b) {}
  bool u8(uint8_t* v) {
    if (pos_ + 1 > b_.size()) return false;
    *v = static_cast<uint8_t>(b_[pos_++]);
    return true;
  }
  bool u16(uint16_t* v) { return fixed(v); }
  bool u32(uint32_t* v) { return fixed(v); }
  bool i32(int32_t* v) { return fixed(v); }
  /// LEB128 as Draco writes it (at most 5 bytes for 32 bits).
  bool varint(uint32_t* v) {
    uint64_t r = 0;
    for (int i = 0; i < 5; ++i) {
      uint8_t byte = 0;
      if (!u8(&byte)) return false;
      r |= static_cast<uint64_t>(byte & 0x7f) << (7 * i);
      if (!(byte & 0x80)) {
        if (r > 0xffffffffu) return false;
        *v = static_cast<uint32_t>(r);
        return true;
      }
    }
    return false;
  }
  bool skip(uint64_t n) {
    if (n > b_.size() - pos_) return false;
    pos_ += n;
    return true;
  }
  size_t remaining() const { return b_.size() - pos_; }

 private:
  template <typename T>
  bool fixed(T* v) {  // little-endian
    if (pos_ + sizeof(T) > b_.size()) return false;
    uint64_t r = 0;
    for (size_t i = 0; i < sizeof(T); ++i)
      r |= static_cast<uint64_t>(static_cast<uint8_t>(b_[pos_ + i])) << (8 * i);
    pos_ += sizeof(T);
    std::memcpy(v, &r, sizeof(T));  // little-endian host (x86-64, arm64)
    return true;
  }
  std::string_view b_;
  size_t pos_ = 0;
};

// A point cloud's attribute declarations, which follow its point count: Draco's decoder sizes
// per-attribute tables by them before reading any value, so absurd ones (a 173-component
// "normal", found by fuzz_draco, made its kd-tree decoder ask for 8.3 GB from 44 bytes) are
// refused here. A scan's attributes have at most 4 components (positions, normals, colours, UVs).
Status check_point_cloud_attributes(ByteReader& r, bool varint_count, bool varint_id) {
  const Status truncated =
      absl::InvalidArgumentError("Draco point cloud: attribute declarations truncated");
  uint8_t decoders = 0;
  if (!r.u8(&decoders)) return truncated;
  if (decoders == 0) return absl::InvalidArgumentError("Draco point cloud has no attributes");
  // The first decoder's attributes are enough: the decoder allocates for it before the next.
  uint32_t attributes = 0;
  if (!(varint_count ? r.varint(&attributes) : r.u32(&attributes))) return truncated;
  if (attributes == 0 || attributes > 32) {
    return absl::InvalidArgumentError(absl::StrCat("Draco point cloud declares ", attributes,
                                                   " attributes in one decoder (1 to 32)"));
  }
  for (uint32_t a = 0; a < attributes; ++a) {
    uint8_t type = 0, data_type = 0, components = 0, normalized = 0;
    if (!r.u8(&type) || !r.u8(&data_type) || !r.u8(&components) || !r.u8(&normalized)) {
      return truncated;
    }
    uint32_t id = 0;
    uint16_t id16 = 0;
    if (!(varint_id ? r.varint(&id) : r.u16(&id16))) return truncated;
    if (components < 1 || components > 4) {
      return absl::InvalidArgumentError(absl::StrCat("Draco point cloud attribute ", a, " has ",
                                                     components,
                                                     " components (a scan's have 1 to 4)"));
    }
    // draco::GeometryAttribute::Type POSITION..GENERIC, draco::DataType INT8..BOOL. (Draco reads
    // `normalized` as a bool: any value is one.)
    if (type > 4 || data_type < 1 || data_type > 11) {
      return absl::InvalidArgumentError(absl::StrCat("Draco point cloud attribute ", a,
                                                     " is malformed (type ", type, ", data type ",
                                                     data_type, ")"));
    }
  }
  return absl::OkStatus();
}

constexpr int kMaxMetadataDepth = 32;

// Walks one metadata record as Draco's MetadataDecoder reads it (entry values are
// varint-sized, not uint8 as the spec text says), bounding depth and sizes.
Status skip_metadata(ByteReader& r, int depth) {
  if (depth > kMaxMetadataDepth) {
    return absl::InvalidArgumentError(
        absl::StrCat("Draco metadata is nested deeper than ", kMaxMetadataDepth, " levels"));
  }
  const Status truncated = absl::InvalidArgumentError("Draco metadata is truncated or malformed");
  uint32_t entries = 0;
  if (!r.varint(&entries)) return truncated;
  for (uint32_t i = 0; i < entries; ++i) {
    uint8_t name_len = 0;
    uint32_t size = 0;
    if (!r.u8(&name_len) || !r.skip(name_len) || !r.varint(&size) || size == 0 || !r.skip(size)) {
      return truncated;
    }
  }
  uint32_t subs = 0;
  if (!r.varint(&subs)) return truncated;
  for (uint32_t i = 0; i < subs; ++i) {
    uint8_t name_len = 0;
    if (!r.u8(&name_len) || !r.skip(name_len)) return truncated;
    SCANRIG_RETURN_IF_ERROR(skip_metadata(r, depth + 1));
  }
  return absl::OkStatus();
}

}  // namespace

Status DracoEncodeSettings::validate() const {
  SCANRIG_RETURN_IF_ERROR(check_bits(position_quantization_bits, "position_quantization_bits"));
  SCANRIG_RETURN_IF_ERROR(check_bits(normal_quantization_bits, "normal_quantization_bits"));
  SCANRIG_RETURN_IF_ERROR(check_bits(uv_quantization_bits, "uv_quantization_bits"));
  if (compression_level < 0 || compression_level > 10) {
    return absl::InvalidArgumentError(
        absl::StrCat("compression_level is ", compression_level, "; must be 0 to 10"));
  }
  return absl::OkStatus();
}

StatusOr<DracoHeaderInfo> inspect_draco(std::string_view bytes) {
  ByteReader r(bytes);
  DracoHeaderInfo info;
  const Status truncated = absl::InvalidArgumentError("Draco header is truncated");
  SCANRIG_ASSIGN_OR_RETURN(const DracoPreamble preamble, parse_draco_preamble(bytes));
  r.skip(kDracoPreambleBytes);
  const int major = preamble.version_major, minor = preamble.version_minor;
  const uint16_t flags = preamble.flags;
  info.version_major = major;
  info.version_minor = minor;
  info.is_mesh = preamble.is_mesh;
  info.encoder_method = preamble.encoder_method;
  const int version = major * 256 + minor;
  auto at_least = [&](int ma, int mi) { return version >= ma * 256 + mi; };
  info.has_metadata = (flags & 0x8000) != 0;
  if (info.has_metadata && at_least(1, 3)) {
    uint32_t n = 0;
    if (!r.varint(&n)) return truncated;
    for (uint32_t i = 0; i < n; ++i) {
      uint32_t id = 0;
      if (!r.varint(&id)) return truncated;
      SCANRIG_RETURN_IF_ERROR(skip_metadata(r, 0));
    }
    SCANRIG_RETURN_IF_ERROR(skip_metadata(r, 0));
  }
  if (!info.is_mesh) {
    int32_t points = 0;  // both point-cloud methods: a fixed int32
    if (!r.i32(&points)) return truncated;
    if (points < 0) return absl::InvalidArgumentError("Draco point count is negative");
    info.vertex_count = info.allocated_vertex_count = points;
    info.vertex_count_is_point_count = true;
    SCANRIG_RETURN_IF_ERROR(check_point_cloud_attributes(r, at_least(2, 0), at_least(1, 3)));
    // Before bitstream 2.3 a kd-tree point cloud's float attributes carry a second point count
    // of their own, which Draco allocates for without comparing it to the header's (38 bytes
    // asked for 2 GB). Current encoders (Draco 1.3 on, 2018) write 2.3.
    if (info.encoder_method == 1 && !at_least(2, 3)) {
      return absl::InvalidArgumentError(
          absl::StrCat("Draco kd-tree point cloud uses bitstream ", major, ".", minor,
                       "; only 2.3 and later are accepted (re-encode it with Draco 1.3 or later)"));
    }
    return info;
  }
  auto count = [&](uint32_t* v) { return at_least(2, 2) ? r.varint(v) : r.u32(v); };
  if (info.encoder_method == 0) {
    uint32_t faces = 0, points = 0;
    if (!count(&faces) || !count(&points)) return truncated;
    info.face_count = faces;
    info.vertex_count = info.allocated_vertex_count = points;
    info.vertex_count_is_point_count = true;
    return info;
  }
  uint8_t traversal = 0;
  if (!r.u8(&traversal)) return truncated;
  if (traversal > 2) {
    return absl::InvalidArgumentError(
        absl::StrCat("Draco edgebreaker traversal type ", int{traversal}, " is unknown"));
  }
  info.edgebreaker_traversal = traversal;
  auto ebcount = [&](uint32_t* v) { return at_least(2, 0) ? r.varint(v) : r.u32(v); };
  uint32_t new_vertices = 0, vertices = 0, faces = 0, symbols = 0, split_symbols = 0;
  uint8_t attribute_data = 0;
  if (!at_least(2, 2) && !ebcount(&new_vertices)) return truncated;
  if (!ebcount(&vertices) || !ebcount(&faces) || !r.u8(&attribute_data) || !ebcount(&symbols) ||
      !ebcount(&split_symbols)) {
    return truncated;
  }
  if (symbols > faces) {
    return absl::InvalidArgumentError(
        absl::StrCat("Draco header has ", symbols, " edgebreaker symbols for ", faces, " faces"));
  }
  info.face_count = faces;
  info.vertex_count = vertices;
  info.allocated_vertex_count = int64_t{vertices} + split_symbols;
  return info;
}

Status check_draco_header(const DracoHeaderInfo& info, size_t byte_size, const IoLimits& limits) {
  const GeometryLimits& g = limits.geometry;
  if (info.allocated_vertex_count > g.max_vertices) {
    return absl::ResourceExhaustedError(
        absl::StrCat("Draco header claims ", info.allocated_vertex_count,
                     " vertices, more than the limit of ", g.max_vertices));
  }
  if (info.face_count > g.max_faces) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "Draco header claims ", info.face_count, " faces, more than the limit of ", g.max_faces));
  }
  const double budget = limits.draco_max_elements_per_byte * static_cast<double>(byte_size);
  const int64_t elements = std::max(info.face_count, info.allocated_vertex_count);
  if (static_cast<double>(elements) > budget) {
    return absl::InvalidArgumentError(absl::StrCat(
        "Draco header claims ", elements, " ", info.is_mesh ? "faces/vertices" : "points", " in ",
        byte_size, " bytes, more than ", limits.draco_max_elements_per_byte,
        " per byte: the counts are not plausible for the file size"));
  }
  if (info.vertex_count == 0) return absl::InvalidArgumentError("Draco file has no vertices");
  if (info.is_mesh && info.face_count == 0) {
    return absl::InvalidArgumentError("Draco mesh has no faces");
  }
  return absl::OkStatus();
}

StatusOr<std::string> encode_draco(const TriangleMesh& mesh, const DracoEncodeSettings& settings) {
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  SCANRIG_RETURN_IF_ERROR(annotate(validate_mesh(mesh), "encoding Draco"));
  return guarded(
      [&]() -> StatusOr<std::string> {
        draco::Mesh dm;
        const int64_t nv = mesh.vertex_count();
        // Points: one per vertex, or one per distinct (vertex, UV) pair when UVs exist.
        std::vector<std::array<int32_t, 3>> corner_point(mesh.faces.size());
        std::vector<std::pair<int32_t, int32_t>> point_key;  // (vertex, uv)
        if (mesh.has_uvs()) {
          std::vector<std::pair<std::pair<int32_t, int32_t>, int64_t>> corners;
          corners.reserve(mesh.faces.size() * 3);
          for (size_t f = 0; f < mesh.faces.size(); ++f) {
            for (int k = 0; k < 3; ++k) {
              corners.push_back(
                  {{mesh.faces[f][k], mesh.uv_faces[f][k]}, static_cast<int64_t>(3 * f + k)});
            }
          }
          std::sort(corners.begin(), corners.end());
          for (size_t i = 0; i < corners.size(); ++i) {
            if (i == 0 || corners[i].first != corners[i - 1].first)
              point_key.push_back(corners[i].first);
            corner_point[corners[i].second / 3][corners[i].second % 3] =
                static_cast<int32_t>(point_key.size() - 1);
          }
        } else {
          for (size_t f = 0; f < mesh.faces.size(); ++f) corner_point[f] = mesh.faces[f];
        }
        const bool identity = !mesh.has_uvs();
        const int64_t np = identity ? nv : static_cast<int64_t>(point_key.size());
        dm.set_num_points(static_cast<uint32_t>(np));
        draco::PointAttribute* pos = add_attribute(dm, draco::GeometryAttribute::POSITION, 3,
                                                   draco::DT_FLOAT32, false, nv, identity);
        for (int64_t i = 0; i < nv; ++i) set_vec3(pos, i, mesh.positions[i]);
        draco::PointAttribute* nrm = nullptr;
        draco::PointAttribute* col = nullptr;
        draco::PointAttribute* tex = nullptr;
        if (mesh.has_normals()) {
          nrm = add_attribute(dm, draco::GeometryAttribute::NORMAL, 3, draco::DT_FLOAT32, false, nv,
                              identity);
          for (int64_t i = 0; i < nv; ++i) set_vec3(nrm, i, mesh.normals[i]);
        }
        if (mesh.has_colors()) {
          col = add_attribute(dm, draco::GeometryAttribute::COLOR, 4, draco::DT_UINT8, true, nv,
                              identity);
          for (int64_t i = 0; i < nv; ++i) set_color(col, i, mesh.colors[i]);
        }
        if (mesh.has_uvs()) {
          tex = add_attribute(dm, draco::GeometryAttribute::TEX_COORD, 2, draco::DT_FLOAT32, false,
                              static_cast<int64_t>(mesh.uvs.size()), false);
          for (size_t i = 0; i < mesh.uvs.size(); ++i) {
            const float f[2] = {static_cast<float>(mesh.uvs[i].x),
                                static_cast<float>(mesh.uvs[i].y)};
            tex->SetAttributeValue(draco::AttributeValueIndex(static_cast<uint32_t>(i)), f);
          }
          for (int64_t p = 0; p < np; ++p) {
            const draco::PointIndex pi(static_cast<uint32_t>(p));
            const draco::AttributeValueIndex v(static_cast<uint32_t>(point_key[p].first));
            pos->SetPointMapEntry(pi, v);
            if (nrm) nrm->SetPointMapEntry(pi, v);
            if (col) col->SetPointMapEntry(pi, v);
            tex->SetPointMapEntry(
                pi, draco::AttributeValueIndex(static_cast<uint32_t>(point_key[p].second)));
          }
        }
        dm.SetNumFaces(mesh.faces.size());
        for (size_t f = 0; f < mesh.faces.size(); ++f) {
          draco::Mesh::Face face;
          for (int k = 0; k < 3; ++k)
            face[k] = draco::PointIndex(static_cast<uint32_t>(corner_point[f][k]));
          dm.SetFace(draco::FaceIndex(static_cast<uint32_t>(f)), face);
        }
        draco::Encoder enc;
        configure(enc, settings);
        enc.SetEncodingMethod(draco::MESH_EDGEBREAKER_ENCODING);
        draco::EncoderBuffer buf;
        SCANRIG_RETURN_IF_ERROR(
            from_draco(enc.EncodeMeshToBuffer(dm, &buf), "Draco mesh encoding failed"));
        return std::string(buf.data(), buf.size());
      },
      "encoding Draco mesh");
}

StatusOr<std::string> encode_draco(const PointCloud& cloud, const DracoEncodeSettings& settings) {
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  SCANRIG_RETURN_IF_ERROR(annotate(validate_point_cloud(cloud), "encoding Draco"));
  return guarded(
      [&]() -> StatusOr<std::string> {
        draco::PointCloud pc;
        const int64_t n = cloud.size();
        pc.set_num_points(static_cast<uint32_t>(n));
        draco::PointAttribute* pos = add_attribute(pc, draco::GeometryAttribute::POSITION, 3,
                                                   draco::DT_FLOAT32, false, n, true);
        for (int64_t i = 0; i < n; ++i) set_vec3(pos, i, cloud.positions[i]);
        if (cloud.has_normals()) {
          draco::PointAttribute* a = add_attribute(pc, draco::GeometryAttribute::NORMAL, 3,
                                                   draco::DT_FLOAT32, false, n, true);
          for (int64_t i = 0; i < n; ++i) set_vec3(a, i, cloud.normals[i]);
        }
        if (!cloud.colors.empty()) {
          draco::PointAttribute* a =
              add_attribute(pc, draco::GeometryAttribute::COLOR, 4, draco::DT_UINT8, true, n, true);
          for (int64_t i = 0; i < n; ++i) set_color(a, i, cloud.colors[i]);
        }
        draco::Encoder enc;
        configure(enc, settings);
        draco::EncoderBuffer buf;
        SCANRIG_RETURN_IF_ERROR(from_draco(enc.EncodePointCloudToBuffer(pc, &buf),
                                           "Draco point-cloud encoding failed"));
        return std::string(buf.data(), buf.size());
      },
      "encoding Draco point cloud");
}

namespace {

Status read_vec3(const draco::PointAttribute* a, uint32_t i, Vec3* out) {
  float f[3];
  if (!a->ConvertValue<float>(draco::AttributeValueIndex(i), 3, f)) {
    return absl::InvalidArgumentError("Draco attribute value cannot be read as 3 floats");
  }
  *out = {f[0], f[1], f[2]};
  return absl::OkStatus();
}

Status read_color(const draco::PointAttribute* a, uint32_t i, Rgba8* out) {
  uint8_t c[4] = {0, 0, 0, 255};
  if (!a->ConvertValue<uint8_t>(draco::AttributeValueIndex(i),
                                static_cast<int8_t>(std::min<int>(4, a->num_components())), c)) {
    return absl::InvalidArgumentError("Draco colour cannot be read as bytes");
  }
  *out = {c[0], c[1], c[2], a->num_components() >= 4 ? c[3] : uint8_t{255}};
  return absl::OkStatus();
}

StatusOr<Scan> convert(const draco::PointCloud& pc, const draco::Mesh* dm, const IoLimits& limits) {
  Scan scan;
  const draco::PointAttribute* pos = pc.GetNamedAttribute(draco::GeometryAttribute::POSITION);
  if (!pos || pos->num_components() != 3) {
    return absl::InvalidArgumentError("Draco file has no 3-component position attribute");
  }
  const draco::PointAttribute* nrm = pc.GetNamedAttribute(draco::GeometryAttribute::NORMAL);
  if (nrm && nrm->num_components() != 3) nrm = nullptr;
  const draco::PointAttribute* col = pc.GetNamedAttribute(draco::GeometryAttribute::COLOR);
  if (col && col->num_components() < 3) col = nullptr;
  const uint32_t np = pc.num_points();
  const GeometryLimits& g = limits.geometry;
  if (np > g.max_vertices || pos->size() > static_cast<size_t>(g.max_vertices)) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "decoded Draco geometry has ", np, " points, more than the limit of ", g.max_vertices));
  }
  if (!dm) {
    scan.kind = Scan::Kind::kPointCloud;
    PointCloud& c = scan.cloud;
    c.positions.resize(np);
    for (uint32_t p = 0; p < np; ++p) {
      SCANRIG_RETURN_IF_ERROR(
          read_vec3(pos, pos->mapped_index(draco::PointIndex(p)).value(), &c.positions[p]));
    }
    if (nrm) {
      c.normals.resize(np);
      for (uint32_t p = 0; p < np; ++p) {
        SCANRIG_RETURN_IF_ERROR(
            read_vec3(nrm, nrm->mapped_index(draco::PointIndex(p)).value(), &c.normals[p]));
      }
    }
    if (col) {
      c.colors.resize(np);
      for (uint32_t p = 0; p < np; ++p) {
        SCANRIG_RETURN_IF_ERROR(
            read_color(col, col->mapped_index(draco::PointIndex(p)).value(), &c.colors[p]));
      }
    }
    SCANRIG_RETURN_IF_ERROR(annotate(validate_point_cloud(c, g), "Draco"));
    return scan;
  }
  // Mesh: vertices are the position values; Draco points are (vertex, other attributes) tuples.
  TriangleMesh& m = scan.mesh;
  const uint32_t nv = static_cast<uint32_t>(pos->size());
  m.positions.resize(nv);
  for (uint32_t i = 0; i < nv; ++i) SCANRIG_RETURN_IF_ERROR(read_vec3(pos, i, &m.positions[i]));
  std::vector<uint32_t> vertex_of_point(np);
  for (uint32_t p = 0; p < np; ++p) {
    const uint32_t v = pos->mapped_index(draco::PointIndex(p)).value();
    if (v >= nv) return absl::InvalidArgumentError("Draco point maps outside the position values");
    vertex_of_point[p] = v;
  }
  const draco::PointAttribute* tex = dm->GetNamedAttribute(draco::GeometryAttribute::TEX_COORD);
  if (tex && tex->num_components() != 2) tex = nullptr;
  if (tex) {
    m.uvs.resize(tex->size());
    for (uint32_t i = 0; i < tex->size(); ++i) {
      float f[2];
      if (!tex->ConvertValue<float>(draco::AttributeValueIndex(i), 2, f)) {
        return absl::InvalidArgumentError("Draco texture coordinate cannot be read");
      }
      m.uvs[i] = {f[0], f[1]};
    }
  }
  int64_t dropped = 0;
  m.faces.reserve(dm->num_faces());
  for (draco::FaceIndex f(0); f < dm->num_faces(); ++f) {
    const draco::Mesh::Face& face = dm->face(f);
    Face t{}, tu{};
    for (int k = 0; k < 3; ++k) {
      const uint32_t p = face[k].value();
      if (p >= np) return absl::InvalidArgumentError("Draco face refers to a missing point");
      t[k] = static_cast<int32_t>(vertex_of_point[p]);
      if (tex) tu[k] = static_cast<int32_t>(tex->mapped_index(face[k]).value());
    }
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      ++dropped;
      continue;
    }
    m.faces.push_back(t);
    if (tex) m.uv_faces.push_back(tu);
  }
  if (dropped > 0) spdlog::warn("Draco: dropped {} triangle(s) that repeat a vertex", dropped);
  if (nrm) {
    m.normals.assign(nv, Vec3{});
    for (uint32_t p = 0; p < np; ++p) {
      Vec3 n;
      SCANRIG_RETURN_IF_ERROR(read_vec3(nrm, nrm->mapped_index(draco::PointIndex(p)).value(), &n));
      m.normals[vertex_of_point[p]] += n;
    }
    for (Vec3& n : m.normals) n = normalized(n);
  }
  if (col) {
    m.colors.resize(nv);
    for (uint32_t p = 0; p < np; ++p) {
      SCANRIG_RETURN_IF_ERROR(read_color(col, col->mapped_index(draco::PointIndex(p)).value(),
                                         &m.colors[vertex_of_point[p]]));
    }
  }
  SCANRIG_RETURN_IF_ERROR(annotate(validate_mesh(m, g), "Draco"));
  return scan;
}

}  // namespace

StatusOr<Scan> decode_draco(std::string_view bytes, const IoLimits& limits) {
  SCANRIG_RETURN_IF_ERROR(limits.validate());
  if (bytes.empty()) return absl::InvalidArgumentError("Draco input is empty");
  if (static_cast<int64_t>(bytes.size()) > limits.max_file_bytes) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "Draco input is ", bytes.size(), " bytes, more than the limit of ", limits.max_file_bytes));
  }
  SCANRIG_ASSIGN_OR_RETURN(const DracoHeaderInfo info, inspect_draco(bytes));
  SCANRIG_RETURN_IF_ERROR(check_draco_header(info, bytes.size(), limits));
  try {
    draco::DecoderBuffer buf;
    buf.Init(bytes.data(), bytes.size());
    draco::Decoder dec;
    if (info.is_mesh) {
      auto r = dec.DecodeMeshFromBuffer(&buf);
      if (!r.ok()) return from_draco(r.status(), "Draco mesh does not decode");
      return convert(*r.value(), r.value().get(), limits);
    }
    auto r = dec.DecodePointCloudFromBuffer(&buf);
    if (!r.ok()) return from_draco(r.status(), "Draco point cloud does not decode");
    return convert(*r.value(), nullptr, limits);
  } catch (const std::bad_alloc&) {
    return absl::ResourceExhaustedError("decoding Draco: out of memory");
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat("decoding Draco: ", e.what()));
  }
}

}  // namespace scanrig
