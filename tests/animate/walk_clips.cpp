#include "animate/walk_clips.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "animate/foot_contact.h"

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

std::vector<FootHeights> foot_heights(const Skeleton& skeleton, const TriangleMesh& rest,
                                      const std::vector<Pose>& poses, double floor_y_m) {
  std::vector<int> feet[2];
  for (int v = 0; v < rest.vertex_count(); ++v)
    for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
      if (rest.skin[v].weight[k] < 0.5) continue;
      if (rest.skin[v].bone[k] == kLAnkle) feet[0].push_back(v);
      if (rest.skin[v].bone[k] == kRAnkle) feet[1].push_back(v);
    }
  std::vector<FootHeights> heights;
  for (const Pose& pose : poses) {
    const auto low = lowest_foot_points(skeleton, rest, feet[0], feet[1], pose);
    heights.push_back({std::min(low[0], low[1]) - floor_y_m, std::max(low[0], low[1]) - floor_y_m});
  }
  return heights;
}

}  // namespace scanrig::testing
