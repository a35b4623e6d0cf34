#include "model/landmarks.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>
#include <system_error>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "core/file_io.h"

namespace scanrig {
namespace {

using json = nlohmann::json;

// The vocabulary, in a stable order; LANDMARKS.md documents the same table.
const std::vector<LandmarkInfo>& vocabulary_table() {
  using K = LandmarkKind;
  static const std::vector<LandmarkInfo> table = {
      // Joint centres (H-Anim names, paper section 3.2).
      {"humanoid_root", K::kJoint, "centre of the pelvis, between the hip joints", false},
      {"vl1", K::kJoint, "first lumbar vertebra, centre of the body at the waist", false},
      {"skullbase", K::kJoint, "top of the neck: the atlanto-occipital joint", false},
      {"l_sternoclavicular", K::kJoint, "left sternoclavicular joint (inner end of the clavicle)",
       false},
      {"r_sternoclavicular", K::kJoint, "right sternoclavicular joint (inner end of the clavicle)",
       false},
      {"l_shoulder", K::kJoint, "left shoulder (glenohumeral) joint centre", true},
      {"r_shoulder", K::kJoint, "right shoulder (glenohumeral) joint centre", true},
      {"l_elbow", K::kJoint, "left elbow joint centre", true},
      {"r_elbow", K::kJoint, "right elbow joint centre", true},
      {"l_wrist", K::kJoint, "left wrist joint centre", true},
      {"r_wrist", K::kJoint, "right wrist joint centre", true},
      {"l_hip", K::kJoint, "left hip joint centre (head of the femur)", true},
      {"r_hip", K::kJoint, "right hip joint centre (head of the femur)", true},
      {"l_knee", K::kJoint, "left knee joint centre", true},
      {"r_knee", K::kJoint, "right knee joint centre", true},
      {"l_ankle", K::kJoint, "left ankle joint centre", true},
      {"r_ankle", K::kJoint, "right ankle joint centre", true},
      // Extremities: the far ends of the head, hand and foot segments.
      {"head_top", K::kExtremity, "top of the head (vertex of the skull)", false},
      {"l_hand_tip", K::kExtremity, "tip of the left middle finger", false},
      {"r_hand_tip", K::kExtremity, "tip of the right middle finger", false},
      {"l_toe_tip", K::kExtremity, "tip of the left foot (longest toe)", false},
      {"r_toe_tip", K::kExtremity, "tip of the right foot (longest toe)", false},
      // MPEG-4 facial definition points (ISO/IEC 14496-2 Annex C); left is the subject's left.
      {"fdp_2.1", K::kFacial, "bottom of the chin", false},
      {"fdp_2.10", K::kFacial, "chin boss (most prominent point at the front of the chin)", false},
      {"fdp_3.5", K::kFacial, "centre of the pupil of the left eye", false},
      {"fdp_3.6", K::kFacial, "centre of the pupil of the right eye", false},
      {"fdp_3.7", K::kFacial, "left corner of the left eye (outer corner)", false},
      {"fdp_3.8", K::kFacial, "left corner of the right eye (inner corner)", false},
      {"fdp_3.11", K::kFacial, "right corner of the left eye (inner corner)", false},
      {"fdp_3.12", K::kFacial, "right corner of the right eye (outer corner)", false},
      {"fdp_8.1", K::kFacial, "middle of the outer contour of the upper lip", false},
      {"fdp_8.2", K::kFacial, "middle of the outer contour of the lower lip", false},
      {"fdp_8.3", K::kFacial, "left corner of the outer lip contour (mouth corner)", false},
      {"fdp_8.4", K::kFacial, "right corner of the outer lip contour (mouth corner)", false},
      {"fdp_9.1", K::kFacial, "left nostril border", false},
      {"fdp_9.2", K::kFacial, "right nostril border", false},
      {"fdp_9.3", K::kFacial, "nose tip", false},
      {"fdp_11.1", K::kFacial, "middle of the border between hair and forehead", false},
  };
  return table;
}

Status invalid(std::string_view what) { return absl::InvalidArgumentError(std::string(what)); }

// Three finite numbers, scaled to metres.
StatusOr<Vec3> parse_vec3(const json& v, double scale, const std::string& what) {
  if (!v.is_array()) {
    return invalid(absl::StrCat(what, " must be an array of three numbers, got ", v.type_name()));
  }
  if (v.size() != 3) {
    return invalid(absl::StrCat(what, " has ", v.size(), " values, expected three (x, y, z)"));
  }
  Vec3 out;
  for (int i = 0; i < 3; ++i) {
    const json& c = v[i];
    if (!c.is_number()) {
      return invalid(
          absl::StrCat(what, " value ", i, " is not a number (it is ", c.type_name(), ")"));
    }
    const double x = c.get<double>();
    if (!std::isfinite(x)) return invalid(absl::StrCat(what, " value ", i, " is not finite"));
    out[i] = x * scale;
  }
  return out;
}

Status check_range(Vec3 p, const std::string& what, const LandmarkLimits& limits) {
  const double m = std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z)});
  if (!std::isfinite(m) || m > limits.max_abs_coordinate_m) {
    return invalid(absl::StrCat(what, " has coordinate ", m, " m, beyond the limit of ",
                                limits.max_abs_coordinate_m, " m"));
  }
  return absl::OkStatus();
}

Status check_name(const std::string& name, const char* section) {
  if (!find_landmark(name)) {
    return absl::InvalidArgumentError(absl::StrCat("unknown landmark \"", name, "\" in \"", section,
                                                   "\" (see worker/geometry/model/LANDMARKS.md "
                                                   "for the vocabulary)"));
  }
  return absl::OkStatus();
}

json vec_json(Vec3 v) { return json::array({v.x, v.y, v.z}); }

}  // namespace

const std::vector<LandmarkInfo>& landmark_vocabulary() { return vocabulary_table(); }

std::optional<LandmarkInfo> find_landmark(std::string_view name) {
  for (const LandmarkInfo& info : vocabulary_table()) {
    if (info.name == name) return info;
  }
  return std::nullopt;
}

StatusOr<LandmarkSet> parse_landmarks_json(std::string_view text, const LandmarkLimits& limits) {
  if (text.size() > limits.max_bytes) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "landmark file has ", text.size(), " bytes, more than the limit of ", limits.max_bytes));
  }
  // nlohmann keeps the last of two equal keys without a word, which would hide a landmark
  // clicked twice; the parser callback sees every key, so it finds duplicates in any object.
  std::vector<std::set<std::string>> keys_stack;
  std::string duplicate;
  int depth_limit_hit = 0;
  json::parser_callback_t callback = [&](int depth, json::parse_event_t event, json& parsed) {
    if (depth > 8) depth_limit_hit = depth;
    switch (event) {
      case json::parse_event_t::object_start:
        keys_stack.emplace_back();
        break;
      case json::parse_event_t::object_end:
        if (!keys_stack.empty()) keys_stack.pop_back();
        break;
      case json::parse_event_t::key:
        if (!keys_stack.empty() && parsed.is_string()) {
          const std::string& key = parsed.get_ref<const std::string&>();
          if (!keys_stack.back().insert(key).second && duplicate.empty()) duplicate = key;
        }
        break;
      default:
        break;
    }
    return true;
  };
  const json doc = json::parse(text.begin(), text.end(), callback, /*allow_exceptions=*/false);
  if (doc.is_discarded()) {
    return invalid("landmark file is not valid JSON");
  }
  if (!duplicate.empty()) {
    return invalid(
        absl::StrCat("landmark file has the key \"", duplicate, "\" twice in one object"));
  }
  if (depth_limit_hit > 0) {
    return invalid("landmark file nests objects deeper than a landmark file can");
  }
  if (!doc.is_object()) {
    return invalid(absl::StrCat("landmark file must be a JSON object, got ", doc.type_name()));
  }
  for (const auto& [key, value] : doc.items()) {
    if (key != "units" && key != "points" && key != "rays" && key != "comment") {
      return invalid(absl::StrCat("landmark file has an unknown key \"", key,
                                  "\" (expected units, points, rays, comment)"));
    }
  }
  const auto units_it = doc.find("units");
  if (units_it == doc.end()) {
    return invalid("landmark file has no \"units\" (one of \"m\", \"cm\", \"mm\")");
  }
  if (!units_it->is_string()) return invalid("landmark \"units\" must be a string");
  const std::string& units = units_it->get_ref<const std::string&>();
  double scale = 0;
  if (units == "m") {
    scale = 1.0;
  } else if (units == "cm") {
    scale = 0.01;
  } else if (units == "mm") {
    scale = 0.001;
  } else {
    return invalid(absl::StrCat("landmark units \"", units, "\" are not one of m, cm, mm"));
  }

  LandmarkSet out;
  size_t count = 0;
  const auto count_one = [&]() -> Status {
    if (++count > limits.max_landmarks) {
      return absl::ResourceExhaustedError(absl::StrCat("landmark file has more than the limit of ",
                                                       limits.max_landmarks, " landmarks"));
    }
    return absl::OkStatus();
  };
  if (const auto it = doc.find("points"); it != doc.end()) {
    if (!it->is_object()) {
      return invalid(absl::StrCat("landmark \"points\" must be an object, got ", it->type_name()));
    }
    for (const auto& [name, value] : it->items()) {
      SCANRIG_RETURN_IF_ERROR(count_one());
      SCANRIG_RETURN_IF_ERROR(check_name(name, "points"));
      const std::string what = absl::StrCat("landmark ", name);
      SCANRIG_ASSIGN_OR_RETURN(const Vec3 p, parse_vec3(value, scale, what));
      SCANRIG_RETURN_IF_ERROR(check_range(p, what, limits));
      out.points[name] = p;
    }
  }
  if (const auto it = doc.find("rays"); it != doc.end()) {
    if (!it->is_object()) {
      return invalid(absl::StrCat("landmark \"rays\" must be an object, got ", it->type_name()));
    }
    for (const auto& [name, value] : it->items()) {
      SCANRIG_RETURN_IF_ERROR(count_one());
      SCANRIG_RETURN_IF_ERROR(check_name(name, "rays"));
      if (out.points.count(name) != 0) {
        return invalid(absl::StrCat("landmark ", name, " is given both as a point and as a ray"));
      }
      const std::string what = absl::StrCat("ray landmark ", name);
      if (!value.is_object()) {
        return invalid(absl::StrCat(what, " must be an object with origin and direction"));
      }
      for (const auto& [key, unused] : value.items()) {
        if (key != "origin" && key != "direction") {
          return invalid(
              absl::StrCat(what, " has an unknown key \"", key, "\" (expected origin, direction)"));
        }
      }
      const auto o = value.find("origin");
      const auto d = value.find("direction");
      if (o == value.end()) return invalid(absl::StrCat(what, " has no origin"));
      if (d == value.end()) return invalid(absl::StrCat(what, " has no direction"));
      LandmarkRay ray;
      SCANRIG_ASSIGN_OR_RETURN(ray.origin, parse_vec3(*o, scale, what + " origin"));
      SCANRIG_RETURN_IF_ERROR(check_range(ray.origin, what + " origin", limits));
      // A direction has no unit; scaling it first keeps tiny-but-valid mm directions exact.
      SCANRIG_ASSIGN_OR_RETURN(const Vec3 dir, parse_vec3(*d, 1.0, what + " direction"));
      const double n = norm(dir);
      if (!(n > 1e-12) || !std::isfinite(n)) {
        return invalid(absl::StrCat(what, " has a zero (or vanishing) direction"));
      }
      ray.direction = dir / n;
      out.rays[name] = ray;
    }
  }
  if (count == 0) return invalid("landmark file has no points and no rays");
  return out;
}

StatusOr<LandmarkSet> read_landmarks_file(const std::string& path, const LandmarkLimits& limits) {
  const StatusOr<std::string> text = read_file(path, static_cast<int64_t>(limits.max_bytes));
  if (!text.ok()) return annotate(text.status(), "landmark file");
  auto parsed = parse_landmarks_json(*text, limits);
  if (!parsed.ok()) return annotate(parsed.status(), path);
  return parsed;
}

std::string landmarks_to_json(const LandmarkSet& landmarks) {
  json doc = json::object();
  doc["units"] = "m";
  json points = json::object();
  for (const auto& [name, p] : landmarks.points) points[name] = vec_json(p);
  doc["points"] = std::move(points);
  json rays = json::object();
  for (const auto& [name, r] : landmarks.rays) {
    rays[name] = {{"origin", vec_json(r.origin)}, {"direction", vec_json(normalized(r.direction))}};
  }
  doc["rays"] = std::move(rays);
  return doc.dump(2) + "\n";
}

Status write_landmarks_file(const std::string& path, const LandmarkSet& landmarks) {
  return write_file(path, landmarks_to_json(landmarks));
}

}  // namespace scanrig
