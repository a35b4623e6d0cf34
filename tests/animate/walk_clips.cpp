#include "animate/walk_clips.h"

#include <gtest/gtest.h>

namespace scanrig::testing {

std::vector<WalkClip> retargeted_walks(const std::filesystem::path& data,
                                       const Skeleton& skeleton) {
  std::vector<WalkClip> walks;
  for (const char* file : {"cmu_02_02.bvh", "cmu_12_03.bvh", "makehuman_walk1.bvh"}) {
    auto clip = read_bvh((data / "mocap" / file).string());
    if (!clip.ok()) {
      ADD_FAILURE() << file << ": " << clip.status();
      continue;
    }
    RetargetSettings rs;
    rs.frame_step = clip->frame_time_s < 0.02 ? 4 : 1;  // 120 Hz clips at 30 Hz
    auto motion = retarget(*clip, skeleton, rs);
    if (!motion.ok()) {
      ADD_FAILURE() << file << ": " << motion.status();
      continue;
    }
    walks.push_back({file, std::move(*clip), rs, std::move(*motion)});
  }
  return walks;
}

}  // namespace scanrig::testing
