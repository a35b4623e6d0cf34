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

}  // namespace scanrig
