#pragma once
// Reading and writing scans and meshes by file name or from bytes, dispatching on the format:
// .drc (Draco), .ply, .obj. Every path goes through the validating readers of this module.
#include <filesystem>
#include <string>
#include <string_view>

#include "core/status.h"
#include "io/draco_io.h"
#include "io/obj_io.h"
#include "io/ply_io.h"
#include "io/scan.h"

namespace scanrig {

enum class MeshFormat { kDraco, kPly, kObj };

/// From the extension (case-insensitive): .drc, .ply, .obj.
StatusOr<MeshFormat> format_from_path(const std::filesystem::path& path);
/// From the first bytes: "DRACO", "ply"; anything else that looks like text is taken as OBJ.
StatusOr<MeshFormat> sniff_format(std::string_view bytes);

/// Parses bytes of a known format (e.g. received over the network).
StatusOr<Scan> read_scan_bytes(std::string_view bytes, MeshFormat format,
                               const IoLimits& limits = {});

/// A mesh or a point cloud. Messages are prefixed with the file name.
StatusOr<Scan> read_scan(const std::filesystem::path& path, const IoLimits& limits = {});
/// A triangle mesh; a file holding only points is an error.
StatusOr<TriangleMesh> read_mesh(const std::filesystem::path& path, const IoLimits& limits = {});

struct MeshWriteSettings {
  PlyWriteSettings ply;
  ObjWriteSettings obj;
  DracoEncodeSettings draco;
};

/// Writes by extension. The file is written to a temporary name and renamed, so readers never
/// see half a file.
Status write_mesh(const std::filesystem::path& path, const TriangleMesh& mesh,
                  const MeshWriteSettings& settings = {});
/// .ply or .drc.
Status write_point_cloud(const std::filesystem::path& path, const PointCloud& cloud,
                         const MeshWriteSettings& settings = {});

}  // namespace scanrig
