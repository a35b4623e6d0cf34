#pragma once
// The smallest BVH clip with every construct (ROOT, JOINT, End Site, 6- and 3-channel joints,
// MOTION): a root that moves and turns about Z, a child 1 unit up that turns about X. The BVH
// tests edit it into malformed variants; the fuzzers' seed writer starts from it.
namespace scanrig::testing {

inline constexpr const char* kTinyBvh = R"(HIERARCHY
ROOT hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT spine
  {
    OFFSET 0 1 0
    CHANNELS 3 Xrotation Yrotation Zrotation
    End Site
    {
      OFFSET 0 2 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.5
0 0 0 0 0 0 0 0 0
1 2 3 90 0 0 90 0 0
)";

}  // namespace scanrig::testing
