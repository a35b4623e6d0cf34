#pragma once
// A template is data: the generic control model the pipeline fits to every scan (DESIGN.md 3).
//
// On disk (docs in worker/geometry/model/TEMPLATE_FORMAT.md): NAME.glb, a glTF 2.0 binary with
// the skinned control mesh (positions, normals, TEXCOORD_0 = the pelt UV, JOINTS_0/WEIGHTS_0)
// and a node hierarchy of the 17 joints with inverse bind matrices, plus NAME.template.json
// beside it with what glTF has no place for: DOF axes and bounds, length groups, sites,
// landmark definitions and the seam-aware UV indexing.
#include <string>
#include <vector>

#include "core/status.h"
#include "mesh/triangle_mesh.h"
#include "model/skeleton.h"

namespace scanrig {

/// Where a landmark lives on the template.
struct LandmarkDefinition {
  enum class Kind { kJoint, kSite, kSurface };
  std::string name;  ///< a vocabulary name (model/landmarks.h)
  Kind kind = Kind::kJoint;
  int index = 0;              ///< joint id (kJoint) or index into Skeleton::sites (kSite)
  int face = -1;              ///< kSurface: the triangle
  Vec3 barycentric{1, 0, 0};  ///< kSurface: weights of the triangle's three corners
};

/// Quality of the pelt UV chart.
struct UvChartStats {
  int chart_count = 0;
  int flipped_triangles = 0;
  /// Area-weighted mean and max of the singular-value stretch max(s1, 1/s2) over triangles,
  /// with the chart scaled to the surface's total area (1 = isometric).
  double mean_stretch = 0;
  double max_stretch = 0;
};

struct Template {
  std::string name;
  /// The rest-pose control mesh in metres: positions, normals, uvs + uv_faces (one chart in
  /// [0,1]^2), skin (bones = joint ids).
  TriangleMesh mesh;
  Skeleton skeleton;
  std::vector<LandmarkDefinition> landmarks;
};

/// Checks the mesh (closed, manifold, genus 0), weights (<= 4 influences, >= 0, sum 1, valid
/// bones), one UV chart without flips in [0,1]^2, the skeleton, and that every landmark is
/// defined and in range. The message names the first problem.
Status validate_template(const Template& tmpl);

/// Rest-pose position of a landmark definition (joint centre, site, or surface point).
Vec3 landmark_rest_position(const Template& tmpl, const LandmarkDefinition& def);

Status write_template(const Template& tmpl, const std::string& directory);
/// Reads DIR/NAME.glb + DIR/NAME.template.json and validates them.
StatusOr<Template> read_template(const std::string& directory, const std::string& name);

/// A template by name: "mannequin" (generated), "makehuman" (imported from the MakeHuman files
/// in `makehuman_dir`, default $SCANRIG_MAKEHUMAN_DIR), or a path to a NAME.glb written by
/// write_template().
StatusOr<Template> load_template(const std::string& name_or_path,
                                 const std::string& makehuman_dir = "");

}  // namespace scanrig
