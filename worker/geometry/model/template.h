#pragma once
// A template is data: the generic control model the pipeline fits to every scan (docs/pipeline.md).
//
// On disk (docs in worker/geometry/model/TEMPLATE_FORMAT.md): NAME.glb, a glTF 2.0 binary with
// the skinned control mesh (positions, normals, TEXCOORD_0 = the pelt UV, JOINTS_0/WEIGHTS_0)
// and a node hierarchy of the 17 joints with inverse bind matrices, plus NAME.template.json
// beside it with what glTF has no place for: DOF axes and bounds, length groups, sites,
// landmark definitions and the seam-aware UV indexing.
#include <string>
#include <vector>

#include "core/status.h"
#include "mesh/pelt_uv.h"  // UvChartStats, PeltSettings, PeltReport
#include "mesh/triangle_mesh.h"
#include "model/skeleton.h"

namespace scanrig {

struct TemplateCacheReport;  // model/template_cache.h
struct MannequinShape;       // model/mannequin.h

/// Where a landmark lives on the template.
struct LandmarkDefinition {
  enum class Kind { kJoint, kSite, kSurface };
  std::string name;  ///< a vocabulary name (model/landmarks.h)
  Kind kind = Kind::kJoint;
  int index = 0;              ///< joint id (kJoint) or index into Skeleton::sites (kSite)
  int face = -1;              ///< kSurface: the triangle
  Vec3 barycentric{1, 0, 0};  ///< kSurface: weights of the triangle's three corners
};

struct Template {
  std::string name;
  /// The rest-pose control mesh in metres: positions, normals, uvs + uv_faces (one chart in
  /// [0,1]^2), skin (bones = joint ids).
  TriangleMesh mesh;
  Skeleton skeleton;
  std::vector<LandmarkDefinition> landmarks;
  /// How the template was made (generator and version, or the source files read); written to
  /// the sidecar so an exported template says where it came from.
  std::string provenance;
};

/// Checks the mesh (closed, manifold, genus 0), weights (<= 4 influences, >= 0, sum 1, valid
/// bones), one UV chart without flips in [0,1]^2, the skeleton, and that every landmark is
/// defined and in range. The message names the first problem.
Status validate_template(const Template& tmpl);

/// Pelt seams for a humanoid in the rest pose (docs/pipeline.md, "The three layers"): one tree of
/// shortest paths on the mesh graph, as a texture artist would cut a body -- from the head top down
/// the back of the head and spine to the crotch, from each toe tip along the sole and the inside of
/// the leg, and from each hand tip along the inside of the arm to the armpit and across the back.
/// Edge costs prefer vertices whose normal faces the hidden side of their bone (back of the trunk
/// and head, medial side of the legs, underside of the arms, soles), blended by the skin weights.
/// Needs the skeleton's sites head_top, l/r_hand_tip, l/r_toe_tip and skin weights.
StatusOr<std::vector<Edge>> humanoid_seams(const Template& tmpl);

/// humanoid_seams() then pelt_uv(): replaces tmpl->mesh.uvs / uv_faces with one chart.
StatusOr<PeltReport> apply_humanoid_pelt_uv(Template* tmpl, const PeltSettings& settings = {});

/// Rest-pose position of a landmark definition (joint centre, site, or surface point).
Vec3 landmark_rest_position(const Template& tmpl, const LandmarkDefinition& def);

Status write_template(const Template& tmpl, const std::string& directory);
/// Reads DIR/NAME.glb + DIR/NAME.template.json and validates them.
StatusOr<Template> read_template(const std::string& directory, const std::string& name);

/// A template by name: "mannequin" (generated), "makehuman" (imported from the MakeHuman files
/// in `makehuman_dir`, default $SCANRIG_MAKEHUMAN_DIR), or a path to a NAME.glb written by
/// write_template(). The generated ones come through the template cache
/// (model/template_cache.h); `cache` (optional) says whether it hit.
StatusOr<Template> load_template(const std::string& name_or_path,
                                 const std::string& makehuman_dir = "",
                                 TemplateCacheReport* cache = nullptr);

/// A garment variant of a template (TEMPLATE_FORMAT.md, "Garment variants"), through the
/// template cache: `shape` says which garments (a robe's tube around both legs down to its hem,
/// rest-pose y; a web between an arm and the torso reaching along that arm), the hem rounded to
/// the centimetre and the reaches to a tenth, each clamped to its range. Only the generated
/// `mannequin` has variants; FailedPrecondition for the others, InvalidArgument for a shape
/// that is not finite or has no garment.
StatusOr<Template> load_garment_variant(const std::string& name_or_path,
                                        const MannequinShape& shape,
                                        TemplateCacheReport* cache = nullptr);

}  // namespace scanrig
