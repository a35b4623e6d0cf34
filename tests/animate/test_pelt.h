#pragma once
// A pelt UV chart for a genus-0 humanoid mesh that lacks one: a seam tree from the top of the
// head to the left foot with branches to the right foot and both hands (a tree cut on a sphere
// leaves a disk), flattened by mesh/pelt_uv. Its own file because mesh/pelt_uv.h and
// model/template.h both define UvChartStats in the committed tree.
#include "core/status.h"
#include "mesh/triangle_mesh.h"

namespace scanrig::testing {

Status add_humanoid_pelt(TriangleMesh* mesh);

}  // namespace scanrig::testing
