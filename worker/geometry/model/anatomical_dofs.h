#pragma once
// The paper's 35 rotational DOFs (section 3.1) with anatomical axes and ranges, for a skeleton
// in a rest pose like MakeHuman's default rig: y up, facing +z, arms away from the body in the
// frontal plane, legs down. The axes of the elbows and wrists are derived from the rest-pose arm
// directions, so they follow the template's own arm angle. The mannequin (arms 50 degrees down, its
// own axis conventions) sets its DOFs in model/mannequin.cpp.
#include "model/skeleton.h"

namespace scanrig {

/// Sets `dofs` of every joint from the joints' rest positions (which must be set).
void set_anatomical_dofs(Skeleton* skeleton);

/// The far ends of the segments that end in no joint, rest pose, m.
struct SegmentEnds {
  Vec3 head_top, l_hand_tip, r_hand_tip, l_toe_tip, r_toe_tip;
};

/// Sets every joint's `segment_axis` (the unit direction its length scales along,
/// model/skeleton.h): towards its child joint along the limb or spine, and for the head, hands
/// and feet towards `ends`. Rest positions must be set.
void set_segment_axes(Skeleton* skeleton, const SegmentEnds& ends);

}  // namespace scanrig
