#pragma once
// Biovision Hierarchy (BVH) motion capture: reader and forward kinematics (paper 6.2: "the
// control skeleton is driven from motion capture data").
//
// A BVH file is a HIERARCHY of joints (ROOT / JOINT / End Site, each with an OFFSET from its
// parent and, for joints, a CHANNELS list in any order of X/Y/Zposition and X/Y/Zrotation),
// followed by MOTION: a frame count, a frame time and one row of channel values per frame.
// Rotations are Euler angles in degrees, composed in the order the channels are listed:
// "Zrotation Xrotation Yrotation" means R = Rz * Rx * Ry (column vectors). Lengths are in the
// file's own unit (centimetres, inches, CMU units); retargeting scales them.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "core/vec.h"

namespace scanrig {

enum class BvhChannel : int8_t {
  kXposition,
  kYposition,
  kZposition,
  kXrotation,
  kYrotation,
  kZrotation
};

/// A ROOT, JOINT or End Site. End sites carry no channels; they are named "<parent>/End".
struct BvhJoint {
  std::string name;
  int parent = -1;  ///< index into BvhClip::joints; parents precede children
  Vec3 offset;      ///< from the parent's origin, in the parent's frame (file units)
  std::vector<BvhChannel> channels;
  int first_channel = 0;  ///< column of channels[0] in a frame row
  bool end_site = false;
};

struct BvhClip {
  std::vector<BvhJoint> joints;
  int channel_count = 0;  ///< values per frame
  int frame_count = 0;
  double frame_time_s = 0;     ///< seconds per frame
  std::vector<double> values;  ///< frame-major, frame_count * channel_count

  double value(int frame, int channel) const {
    return values[static_cast<size_t>(frame) * channel_count + channel];
  }
  /// The joint with this exact name, or -1.
  int find(std::string_view name) const;
};

/// Caps on untrusted input. A clip above a cap is rejected with ResourceExhausted.
struct BvhReadSettings {
  int64_t max_file_bytes = 256ll << 20;  ///< the CMU clips are 0.4-2 MB; 256 MB is hours of data
  int max_frames = 1'000'000;            ///< about 2.3 h at 120 Hz
  int max_joints = 2048;                 ///< the MakeHuman default rig has 173 joints + end sites
  int max_channels_per_joint = 6;

  Status validate() const;
};

/// Parses BVH text. Errors name the line and what was expected ("line 12: expected OFFSET,
/// found 'OFSET'"); channel counts that do not match the values, a missing CHANNELS line, zero
/// or absurd frame counts, non-positive frame time and non-finite values are rejected.
StatusOr<BvhClip> parse_bvh(std::string_view text, const BvhReadSettings& settings = {});
/// Reads and parses a .bvh file; the size cap is checked before reading.
StatusOr<BvhClip> read_bvh(const std::string& path, const BvhReadSettings& settings = {});

/// Global rotation and position of every joint of one frame (file units and axes).
struct BvhFramePose {
  std::vector<Mat3> rotation;  ///< joint frame -> world
  std::vector<Vec3> position;  ///< joint origin in the world
};

/// Forward kinematics of frame `frame`, or of the rest pose (all channels zero, the pose the
/// OFFSETs describe) for frame = -1.
BvhFramePose bvh_frame_pose(const BvhClip& clip, int frame);

/// Largest rotation (rad) of any joint's global frame between frames `a` and `b` (valid frames).
double bvh_frame_change_rad(const BvhClip& clip, int a, int b);

/// How many leading frames are a reference pose put before the motion, with the jump out of it:
/// many exporters write the rig's T-pose or rest pose as frame 0, and some blend from it into
/// the motion over a few frames (the CMU walk 02_02: arms swinging 20-31 degrees per 120 Hz
/// frame for four frames). The longest run of leading frames each of whose change to the next
/// exceeds both `min_jump_rad` and `factor` times the clip's median change between neighbouring
/// frames -- the median, not the largest: one glitch later in a clip must not hide the lead-in.
/// At most half the clip; a clip of fewer than 3 frames has none.
int reference_lead_in_frames(const BvhClip& clip, double factor = 3.0, double min_jump_rad = 0.35);

/// Rotation about a principal axis (0 = X, 1 = Y, 2 = Z) by `degrees`.
Mat3 axis_rotation(int axis, double degrees);

}  // namespace scanrig
