#pragma once
// What each part of a scan is: body, garment or prop. A scan that knows (a synthetic subject, a
// scan a booth segmented) carries the label of every vertex as the per-vertex scalar "region"
// (a PLY vertex property of that name), with the values of SurfaceRegion. The metrics split the
// scan's error by these labels (metrics/surface_distance.h).
//
//   std::optional<std::vector<int32_t>> labels = face_regions(scan);   // nullopt: unlabelled
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "mesh/triangle_mesh.h"

namespace scanrig {

enum class SurfaceRegion : int32_t {
  kBody = 0,     ///< skin (or tight clothing) over the body
  kGarment = 1,  ///< loose clothing away from the body: skirts, robes, capes, sleeves
  kProp = 2,     ///< something held or worn that no surface over the body carries
};
inline constexpr int32_t kSurfaceRegionCount = 3;

/// The per-vertex scalar holding the labels.
inline constexpr std::string_view kRegionScalar = "region";

/// "body", "garment", "prop".
std::string_view region_name(int32_t region);

/// The label of every face of `mesh` from its vertices' labels (the largest of the three, so a
/// face where a garment meets the body counts as garment); nullopt when the mesh has no
/// "region" scalar. InvalidArgument when a label is not one of SurfaceRegion's values.
StatusOr<std::optional<std::vector<int32_t>>> face_regions(const TriangleMesh& mesh);

}  // namespace scanrig
