#pragma once
// The walk clips of ../shared/data/mocap the animation tests drive the mannequin with.
#include <filesystem>
#include <string>
#include <vector>

#include "animate/bvh.h"
#include "animate/retarget.h"

namespace scanrig::testing {

struct WalkClip {
  std::string file;  ///< "cmu_02_02.bvh"
  BvhClip clip;
  RetargetSettings settings;  ///< what it was retargeted with
  RetargetResult motion;
};

/// CMU 02_02 and 12_03 and MakeHuman walk1, each read from `data`/mocap and retargeted onto
/// `skeleton` at 30 Hz (a 120 Hz clip uses every 4th frame). A clip that cannot be read or
/// retargeted fails the test (ADD_FAILURE) and is left out.
std::vector<WalkClip> retargeted_walks(const std::filesystem::path& data, const Skeleton& skeleton);

}  // namespace scanrig::testing
