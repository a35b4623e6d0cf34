#include "io/mesh_file.h"

#include <algorithm>
#include <cctype>
#include <system_error>

#include "absl/strings/str_cat.h"
#include "core/file_io.h"

namespace scanrig {

StatusOr<MeshFormat> format_from_path(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".drc") return MeshFormat::kDraco;
  if (ext == ".ply") return MeshFormat::kPly;
  if (ext == ".obj") return MeshFormat::kObj;
  return absl::InvalidArgumentError(absl::StrCat(path.string(), ": unknown mesh extension '", ext,
                                                 "' (expected .drc, .ply or .obj)"));
}

StatusOr<MeshFormat> sniff_format(std::string_view bytes) {
  if (bytes.substr(0, 5) == "DRACO") return MeshFormat::kDraco;
  if (bytes.substr(0, 4) == "ply\n" || bytes.substr(0, 5) == "ply\r\n") return MeshFormat::kPly;
  const std::string_view head = bytes.substr(0, 4096);
  const bool text = !head.empty() && std::all_of(head.begin(), head.end(), [](char c) {
    const auto u = static_cast<unsigned char>(c);
    return u >= 0x20 || c == '\n' || c == '\r' || c == '\t' || u >= 0x80;
  });
  if (text) return MeshFormat::kObj;
  return absl::InvalidArgumentError("bytes are neither Draco, PLY nor OBJ text");
}

StatusOr<Scan> read_scan_bytes(std::string_view bytes, MeshFormat format, const IoLimits& limits) {
  switch (format) {
    case MeshFormat::kDraco:
      return decode_draco(bytes, limits);
    case MeshFormat::kPly:
      return read_ply(bytes, limits);
    case MeshFormat::kObj: {
      SCANRIG_ASSIGN_OR_RETURN(TriangleMesh m, read_obj(bytes, limits));
      Scan s;
      s.mesh = std::move(m);
      return s;
    }
  }
  return absl::InvalidArgumentError("unknown mesh format");
}

StatusOr<Scan> read_scan(const std::filesystem::path& path, const IoLimits& limits) {
  SCANRIG_ASSIGN_OR_RETURN(const MeshFormat format, format_from_path(path));
  SCANRIG_ASSIGN_OR_RETURN(const std::string bytes,
                           read_file(path.string(), limits.max_file_bytes));
  StatusOr<Scan> scan = read_scan_bytes(bytes, format, limits);
  if (!scan.ok()) return annotate(scan.status(), path.string());
  return scan;
}

StatusOr<TriangleMesh> read_mesh(const std::filesystem::path& path, const IoLimits& limits) {
  SCANRIG_ASSIGN_OR_RETURN(Scan scan, read_scan(path, limits));
  if (!scan.is_mesh()) {
    return absl::InvalidArgumentError(
        absl::StrCat(path.string(), ": holds a point cloud (no faces), a mesh was expected"));
  }
  return std::move(scan.mesh);
}

Status write_mesh(const std::filesystem::path& path, const TriangleMesh& mesh,
                  const MeshWriteSettings& settings) {
  SCANRIG_ASSIGN_OR_RETURN(const MeshFormat format, format_from_path(path));
  StatusOr<std::string> bytes;
  switch (format) {
    case MeshFormat::kDraco:
      bytes = encode_draco(mesh, settings.draco);
      break;
    case MeshFormat::kPly:
      bytes = write_ply(mesh, settings.ply);
      break;
    case MeshFormat::kObj:
      bytes = write_obj(mesh, settings.obj);
      break;
  }
  if (!bytes.ok()) return annotate(bytes.status(), path.string());
  return write_file_atomically(path.string(), *bytes);
}

Status write_point_cloud(const std::filesystem::path& path, const PointCloud& cloud,
                         const MeshWriteSettings& settings) {
  SCANRIG_ASSIGN_OR_RETURN(const MeshFormat format, format_from_path(path));
  StatusOr<std::string> bytes;
  switch (format) {
    case MeshFormat::kDraco:
      bytes = encode_draco(cloud, settings.draco);
      break;
    case MeshFormat::kPly:
      bytes = write_ply(cloud, settings.ply);
      break;
    case MeshFormat::kObj:
      return absl::InvalidArgumentError(
          absl::StrCat(path.string(), ": OBJ output is for meshes; use .ply or .drc for points"));
  }
  if (!bytes.ok()) return annotate(bytes.status(), path.string());
  return write_file_atomically(path.string(), *bytes);
}

}  // namespace scanrig
