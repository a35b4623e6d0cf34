#include "mesh/regions.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"

namespace scanrig {

std::string_view region_name(int32_t region) {
  constexpr std::string_view kNames[kSurfaceRegionCount] = {"body", "garment", "prop"};
  return region >= 0 && region < kSurfaceRegionCount ? kNames[region] : "unknown";
}

StatusOr<std::optional<std::vector<int32_t>>> face_regions(const TriangleMesh& mesh) {
  const auto it = mesh.scalars.find(std::string(kRegionScalar));
  if (it == mesh.scalars.end()) return std::optional<std::vector<int32_t>>();
  const std::vector<double>& labels = it->second;
  if (labels.size() != mesh.positions.size()) {
    return absl::InvalidArgumentError(absl::StrCat("region labels: ", labels.size(), " values for ",
                                                   mesh.positions.size(), " vertices"));
  }
  for (size_t v = 0; v < labels.size(); ++v) {
    const double l = labels[v];
    if (!(l >= 0 && l < kSurfaceRegionCount) || l != std::floor(l)) {
      return absl::InvalidArgumentError(
          absl::StrCat("region label of vertex ", v, " is ", l,
                       "; the labels are 0 (body), 1 (garment) and 2 (prop)"));
    }
  }
  std::vector<int32_t> out(mesh.faces.size());
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    const Face& t = mesh.faces[f];
    out[f] = static_cast<int32_t>(std::max({labels[t[0]], labels[t[1]], labels[t[2]]}));
  }
  return std::optional<std::vector<int32_t>>(std::move(out));
}

}  // namespace scanrig
