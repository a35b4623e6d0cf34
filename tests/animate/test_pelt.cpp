#include "animate/test_pelt.h"

#include "mesh/pelt_uv.h"

namespace scanrig::testing {

Status add_humanoid_pelt(TriangleMesh* mesh) {
  const auto& p = mesh->positions;
  auto extreme = [&](auto better) {
    int best = 0;
    for (int i = 1; i < static_cast<int>(p.size()); ++i)
      if (better(p[i], p[best])) best = i;
    return best;
  };
  const int top = extreme([](Vec3 a, Vec3 b) { return a.y > b.y; });
  const int lfoot = extreme([](Vec3 a, Vec3 b) { return a.y - 0.01 * a.x < b.y - 0.01 * b.x; });
  const int rfoot = extreme([](Vec3 a, Vec3 b) { return a.y + 0.01 * a.x < b.y + 0.01 * b.x; });
  const int lhand = extreme([](Vec3 a, Vec3 b) { return a.x > b.x; });
  const int rhand = extreme([](Vec3 a, Vec3 b) { return a.x < b.x; });
  SCANRIG_ASSIGN_OR_RETURN(const auto seams,
                           seam_tree(*mesh, {top, lfoot}, {rfoot, lhand, rhand}, {}));
  SCANRIG_ASSIGN_OR_RETURN(const auto report, pelt_uv(mesh, seams));
  (void)report;
  return absl::OkStatus();
}

}  // namespace scanrig::testing
