#pragma once
// The walk clips of ../shared/data/mocap the animation tests drive the mannequin with.
#include <filesystem>
#include <string>
#include <vector>

#include "animate/bvh.h"
#include "animate/retarget.h"
#include "mesh/triangle_mesh.h"

namespace scanrig::testing {

struct WalkClip {
  std::string file;  ///< "cmu_02_02.bvh"
  BvhClip clip;
  RetargetSettings settings;  ///< what it was retargeted with
  RetargetResult motion;
};

/// Per frame of `poses`, the lowest skinned vertex of the standing foot (the lower of the two)
/// and of the other foot above `floor_y_m`, m (negative: sunk), the feet being the vertices of
/// `rest` weighted at least 0.5 to kLAnkle and kRAnkle.
struct FootHeights {
  double standing_m = 0;
  double other_m = 0;
};
std::vector<FootHeights> foot_heights(const Skeleton& skeleton, const TriangleMesh& rest,
                                      const std::vector<Pose>& poses, double floor_y_m);

/// CMU 02_02 and 12_03 and MakeHuman walk1, each read from `data`/mocap and retargeted onto
/// `skeleton` at 30 Hz (a 120 Hz clip uses every 4th frame). A clip that cannot be read or
/// retargeted fails the test (ADD_FAILURE) and is left out.
std::vector<WalkClip> retargeted_walks(const std::filesystem::path& data, const Skeleton& skeleton);

}  // namespace scanrig::testing
