#include "animate/bvh.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <sstream>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"
#include "core/file_io.h"

namespace scanrig {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Whitespace-separated tokens with their line numbers, read lazily so a 100 MB MOTION block
// is never copied into a token list.
class Tokenizer {
 public:
  explicit Tokenizer(absl::string_view text) : text_(text) {}

  bool next(absl::string_view* token) {
    while (pos_ < text_.size() && is_space(text_[pos_])) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
    if (pos_ >= text_.size()) return false;
    const size_t start = pos_;
    while (pos_ < text_.size() && !is_space(text_[pos_])) ++pos_;
    *token = text_.substr(start, pos_ - start);
    return true;
  }
  int line() const { return line_; }

 private:
  static bool is_space(char c) {
    return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f';
  }
  absl::string_view text_;
  size_t pos_ = 0;
  int line_ = 1;
};

class Parser {
 public:
  Parser(absl::string_view text, const BvhReadSettings& settings)
      : tok_(text), settings_(settings) {}

  StatusOr<BvhClip> parse() {
    SCANRIG_RETURN_IF_ERROR(expect("HIERARCHY"));
    SCANRIG_RETURN_IF_ERROR(expect("ROOT"));
    SCANRIG_RETURN_IF_ERROR(parse_joint(-1, /*end_site=*/false));
    // A file may hold several roots in theory; every real exporter writes one.
    absl::string_view t;
    SCANRIG_RETURN_IF_ERROR(next(&t, "MOTION"));
    if (t == "ROOT") return error("more than one ROOT is not supported");
    if (t != "MOTION") return error(absl::StrCat("expected MOTION, found '", t, "'"));
    SCANRIG_RETURN_IF_ERROR(expect("Frames:"));
    double frames = 0;
    SCANRIG_RETURN_IF_ERROR(number(&frames, "the frame count"));
    if (frames != std::floor(frames) || frames < 0) {
      return error(absl::StrCat("the frame count must be a whole number, found ", frames));
    }
    if (frames == 0) return error("the clip has no frames (Frames: 0)");
    if (frames > settings_.max_frames) {
      return absl::ResourceExhaustedError(absl::StrCat("line ", tok_.line(), ": ", frames,
                                                       " frames is above the cap of ",
                                                       settings_.max_frames));
    }
    clip_.frame_count = static_cast<int>(frames);
    SCANRIG_RETURN_IF_ERROR(expect("Frame"));
    SCANRIG_RETURN_IF_ERROR(expect("Time:"));
    SCANRIG_RETURN_IF_ERROR(number(&clip_.frame_time_s, "the frame time"));
    if (!(clip_.frame_time_s > 0) || clip_.frame_time_s > 60) {
      return error(absl::StrCat("the frame time must be in (0, 60] s, found ", clip_.frame_time_s));
    }
    if (clip_.channel_count == 0) return error("no joint has CHANNELS: nothing can move");
    const size_t count = static_cast<size_t>(clip_.frame_count) * clip_.channel_count;
    clip_.values.resize(count);
    for (size_t i = 0; i < count; ++i) {
      if (!tok_.next(&t)) {
        return absl::InvalidArgumentError(
            absl::StrCat("the MOTION block ends after ", i, " values, but ", clip_.frame_count,
                         " frames of ", clip_.channel_count, " channels need ", count, " (frame ",
                         i / clip_.channel_count, " is incomplete)"));
      }
      SCANRIG_RETURN_IF_ERROR(parse_number(t, &clip_.values[i], "a channel value"));
    }
    if (tok_.next(&t)) {
      return error(absl::StrCat("found '", t, "' after the last of ", clip_.frame_count,
                                " frames of ", clip_.channel_count,
                                " values: the value count does not match the channels"));
    }
    return std::move(clip_);
  }

 private:
  Status parse_joint(int parent, bool end_site) {
    if (static_cast<int>(clip_.joints.size()) >= settings_.max_joints) {
      return absl::ResourceExhaustedError(
          absl::StrCat("line ", tok_.line(), ": more than ", settings_.max_joints, " joints"));
    }
    BvhJoint joint;
    joint.parent = parent;
    joint.end_site = end_site;
    absl::string_view t;
    if (end_site) {
      SCANRIG_RETURN_IF_ERROR(expect("Site"));
      joint.name = absl::StrCat(clip_.joints[parent].name, "/End");
    } else {
      SCANRIG_RETURN_IF_ERROR(next(&t, "a joint name"));
      if (t == "{") return error("a joint has no name");
      joint.name = std::string(t);
      if (clip_.find(joint.name) >= 0) {
        return error(absl::StrCat("joint name '", joint.name, "' appears twice"));
      }
    }
    SCANRIG_RETURN_IF_ERROR(expect("{"));
    SCANRIG_RETURN_IF_ERROR(expect("OFFSET"));
    for (int k = 0; k < 3; ++k) {
      SCANRIG_RETURN_IF_ERROR(number(&joint.offset[k], "an OFFSET coordinate"));
    }
    const int index = static_cast<int>(clip_.joints.size());
    if (!end_site) {
      SCANRIG_RETURN_IF_ERROR(next(&t, "CHANNELS"));
      if (t != "CHANNELS") {
        return error(
            absl::StrCat("joint '", joint.name, "' has no CHANNELS line (found '", t, "')"));
      }
      double n = 0;
      SCANRIG_RETURN_IF_ERROR(number(&n, "the channel count"));
      if (n != std::floor(n) || n < 1 || n > settings_.max_channels_per_joint) {
        return error(absl::StrCat("joint '", joint.name, "' has a channel count of ", n,
                                  "; expected 1 to ", settings_.max_channels_per_joint));
      }
      joint.first_channel = clip_.channel_count;
      unsigned seen = 0;
      for (int k = 0; k < static_cast<int>(n); ++k) {
        SCANRIG_RETURN_IF_ERROR(next(&t, "a channel name"));
        BvhChannel c;
        if (t == "Xposition") {
          c = BvhChannel::kXposition;
        } else if (t == "Yposition") {
          c = BvhChannel::kYposition;
        } else if (t == "Zposition") {
          c = BvhChannel::kZposition;
        } else if (t == "Xrotation") {
          c = BvhChannel::kXrotation;
        } else if (t == "Yrotation") {
          c = BvhChannel::kYrotation;
        } else if (t == "Zrotation") {
          c = BvhChannel::kZrotation;
        } else {
          return error(absl::StrCat("joint '", joint.name, "' lists ", static_cast<int>(n),
                                    " channels but channel ", k + 1, " is '", t,
                                    "' (expected X/Y/Zposition or X/Y/Zrotation)"));
        }
        const unsigned bit = 1u << static_cast<int>(c);
        if (seen & bit) {
          return error(absl::StrCat("joint '", joint.name, "' lists channel '", t, "' twice"));
        }
        seen |= bit;
        joint.channels.push_back(c);
      }
      clip_.channel_count += static_cast<int>(n);
    }
    clip_.joints.push_back(std::move(joint));
    bool has_child = false;
    while (true) {
      SCANRIG_RETURN_IF_ERROR(next(&t, "JOINT, End Site or }"));
      if (t == "}") break;
      if (end_site) return error(absl::StrCat("expected } to close an End Site, found '", t, "'"));
      if (t == "JOINT") {
        SCANRIG_RETURN_IF_ERROR(parse_joint(index, false));
      } else if (t == "End") {
        SCANRIG_RETURN_IF_ERROR(parse_joint(index, true));
      } else if (t == "CHANNELS" || t == "OFFSET") {
        return error(
            absl::StrCat("joint '", clip_.joints[index].name, "' has a second ", t, " line"));
      } else {
        return error(absl::StrCat("expected JOINT, End Site or } inside joint '",
                                  clip_.joints[index].name, "', found '", t, "'"));
      }
      has_child = true;
    }
    if (!end_site && !has_child) {
      return error(absl::StrCat("joint '", clip_.joints[index].name,
                                "' has neither children nor an End Site"));
    }
    return absl::OkStatus();
  }

  Status next(absl::string_view* t, absl::string_view what) {
    if (!tok_.next(t)) {
      return absl::InvalidArgumentError(
          absl::StrCat("line ", tok_.line(), ": the file ends where ", what, " was expected"));
    }
    return absl::OkStatus();
  }
  Status expect(absl::string_view keyword) {
    absl::string_view t;
    SCANRIG_RETURN_IF_ERROR(next(&t, keyword));
    if (t != keyword) return error(absl::StrCat("expected ", keyword, ", found '", t, "'"));
    return absl::OkStatus();
  }
  Status number(double* out, absl::string_view what) {
    absl::string_view t;
    SCANRIG_RETURN_IF_ERROR(next(&t, what));
    return parse_number(t, out, what);
  }
  Status parse_number(absl::string_view t, double* out, absl::string_view what) {
    // from_chars rejects a leading '+', which some exporters write.
    if (t.size() > 1 && t[0] == '+') t.remove_prefix(1);
    const auto [end, ec] = std::from_chars(t.data(), t.data() + t.size(), *out);
    if (ec != std::errc() || end != t.data() + t.size()) {
      return error(absl::StrCat("expected ", what, " (a number), found '", t, "'"));
    }
    if (!std::isfinite(*out)) return error(absl::StrCat(what, " is not finite ('", t, "')"));
    return absl::OkStatus();
  }
  Status error(absl::string_view message) const {
    return absl::InvalidArgumentError(absl::StrCat("line ", tok_.line(), ": ", message));
  }

  Tokenizer tok_;
  const BvhReadSettings& settings_;
  BvhClip clip_;
};

}  // namespace

int BvhClip::find(std::string_view name) const {
  for (size_t i = 0; i < joints.size(); ++i) {
    if (joints[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

Status BvhReadSettings::validate() const {
  if (max_file_bytes <= 0) return absl::InvalidArgumentError("max_file_bytes must be positive");
  if (max_frames <= 0) return absl::InvalidArgumentError("max_frames must be positive");
  if (max_joints <= 0) return absl::InvalidArgumentError("max_joints must be positive");
  if (max_channels_per_joint < 1 || max_channels_per_joint > 6) {
    return absl::InvalidArgumentError("max_channels_per_joint must be in [1, 6]");
  }
  return absl::OkStatus();
}

StatusOr<BvhClip> parse_bvh(std::string_view text, const BvhReadSettings& settings) {
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  if (static_cast<int64_t>(text.size()) > settings.max_file_bytes) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "the BVH text has ", text.size(), " bytes, above the cap of ", settings.max_file_bytes));
  }
  return Parser(absl::string_view(text.data(), text.size()), settings).parse();
}

StatusOr<BvhClip> read_bvh(const std::string& path, const BvhReadSettings& settings) {
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  StatusOr<std::string> text = read_file(path, settings.max_file_bytes);
  if (!text.ok()) return annotate(text.status(), "BVH file");
  auto clip = parse_bvh(*text, settings);
  if (!clip.ok()) return annotate(clip.status(), absl::StrCat("reading ", path));
  return clip;
}

Mat3 axis_rotation(int axis, double degrees) {
  const double a = degrees * kPi / 180.0;
  const double c = std::cos(a), s = std::sin(a);
  switch (axis) {
    case 0:
      return Mat3{{{{1, 0, 0}, {0, c, -s}, {0, s, c}}}};
    case 1:
      return Mat3{{{{c, 0, s}, {0, 1, 0}, {-s, 0, c}}}};
    default:
      return Mat3{{{{c, -s, 0}, {s, c, 0}, {0, 0, 1}}}};
  }
}

BvhFramePose bvh_frame_pose(const BvhClip& clip, int frame) {
  BvhFramePose pose;
  const size_t n = clip.joints.size();
  pose.rotation.resize(n);
  pose.position.resize(n);
  for (size_t j = 0; j < n; ++j) {
    const BvhJoint& joint = clip.joints[j];
    Mat3 local = Mat3::identity();
    Vec3 translation = joint.offset;
    if (frame >= 0) {
      for (size_t k = 0; k < joint.channels.size(); ++k) {
        const double v = clip.value(frame, joint.first_channel + static_cast<int>(k));
        const int c = static_cast<int>(joint.channels[k]);
        if (c < 3) {
          translation[c] += v;
        } else {
          local = local * axis_rotation(c - 3, v);
        }
      }
    }
    if (joint.parent < 0) {
      pose.rotation[j] = local;
      pose.position[j] = translation;
    } else {
      const Mat3& pr = pose.rotation[joint.parent];
      pose.rotation[j] = pr * local;
      pose.position[j] = pose.position[joint.parent] + pr * translation;
    }
  }
  return pose;
}

double bvh_frame_change_rad(const BvhClip& clip, int a, int b) {
  const BvhFramePose pa = bvh_frame_pose(clip, a), pb = bvh_frame_pose(clip, b);
  double worst = 0;
  for (size_t j = 0; j < clip.joints.size(); ++j) {
    if (clip.joints[j].end_site) continue;
    const Mat3 r = pa.rotation[j].transposed() * pb.rotation[j];
    const double c = std::clamp(0.5 * (r(0, 0) + r(1, 1) + r(2, 2) - 1.0), -1.0, 1.0);
    worst = std::max(worst, std::acos(c));
  }
  return worst;
}

int reference_lead_in_frames(const BvhClip& clip, double factor, double min_jump_rad) {
  if (clip.frame_count < 3) return 0;
  std::vector<double> change(clip.frame_count - 1);
  for (int f = 0; f + 1 < clip.frame_count; ++f) change[f] = bvh_frame_change_rad(clip, f, f + 1);
  std::vector<double> sorted = change;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double jump = std::max(min_jump_rad, factor * sorted[sorted.size() / 2]);
  int lead_in = 0;
  while (lead_in < clip.frame_count / 2 && change[lead_in] > jump) ++lead_in;
  return lead_in;
}

}  // namespace scanrig
