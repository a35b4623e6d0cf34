#pragma once
// The landmark vocabulary (docs in worker/geometry/model/LANDMARKS.md) and landmark files.
//
// A landmark file is JSON:
//   {"units": "m" | "cm" | "mm",
//    "points": {"l_elbow": [x, y, z], ...},
//    "rays":   {"r_knee": {"origin": [x, y, z], "direction": [dx, dy, dz]}, ...}}
// Left and right are the subject's own. A name may appear in points or rays, not both.
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "core/vec.h"

namespace scanrig {

enum class LandmarkKind {
  kJoint,      ///< a joint centre (l_elbow, vl1, ...), name equals the H-Anim joint name
  kExtremity,  ///< head_top, l/r_hand_tip, l/r_toe_tip: defines head, hand and foot lengths
  kFacial,     ///< an MPEG-4 facial definition point (fdp_9.3, ...)
};

struct LandmarkInfo {
  std::string_view name;
  LandmarkKind kind;
  std::string_view description;
  bool required;  ///< the 12 limb joints (shoulders, elbows, wrists, hips, knees, ankles)
};

/// Every landmark name scanrig knows, in a stable order.
const std::vector<LandmarkInfo>& landmark_vocabulary();
/// The vocabulary entry for `name`, or nullopt.
std::optional<LandmarkInfo> find_landmark(std::string_view name);

struct LandmarkRay {
  Vec3 origin;     ///< m
  Vec3 direction;  ///< unit
};

/// Landmarks of one scan, converted to metres.
struct LandmarkSet {
  std::map<std::string, Vec3> points;
  std::map<std::string, LandmarkRay> rays;
};

struct LandmarkLimits {
  size_t max_bytes = 1 << 20;
  size_t max_landmarks = 256;
  double max_abs_coordinate_m = 1000.0;
};

/// Parses and validates a landmark file's bytes: known names, three finite numbers, no name
/// twice (also not once as a point and once as a ray), non-zero ray directions, known units.
StatusOr<LandmarkSet> parse_landmarks_json(std::string_view json,
                                           const LandmarkLimits& limits = {});
StatusOr<LandmarkSet> read_landmarks_file(const std::string& path,
                                          const LandmarkLimits& limits = {});
/// Writes metres. Rays are written with their unit directions.
std::string landmarks_to_json(const LandmarkSet& landmarks);
Status write_landmarks_file(const std::string& path, const LandmarkSet& landmarks);

}  // namespace scanrig
