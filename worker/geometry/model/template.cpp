#include "model/template.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <string>

#include "absl/strings/str_cat.h"
#include "mesh/normals.h"
#include "mesh/topology.h"
#include "mesh/validate.h"
#include "model/landmarks.h"

namespace scanrig {
namespace {

int site_index(const Skeleton& skeleton, const std::string& name) {
  for (size_t i = 0; i < skeleton.sites.size(); ++i)
    if (skeleton.sites[i].name == name) return static_cast<int>(i);
  return -1;
}

int nearest_vertex(const TriangleMesh& mesh, Vec3 p) {
  int best = 0;
  double best_d = 1e300;
  for (int i = 0; i < mesh.vertex_count(); ++i) {
    const double d = squared_norm(mesh.positions[i] - p);
    if (d < best_d) best_d = d, best = i;
  }
  return best;
}

// The side of each bone a seam should hide on, in rest-pose world coordinates (Y up, facing
// +Z, the subject's left at +X).
Vec3 hidden_side(int joint) {
  const Vec3 back{0, 0, -1};
  auto side = [](int j) {
    switch (j) {
      case kLSternoclavicular:
      case kLShoulder:
      case kLElbow:
      case kLWrist:
      case kLHip:
      case kLKnee:
      case kLAnkle:
        return 1.0;
      default:
        return -1.0;
    }
  };
  switch (joint) {
    case kRoot:
    case kVl1:
    case kSkullbase:
      return back;
    case kLSternoclavicular:
    case kRSternoclavicular:
      return normalized(Vec3{0, -0.5, -1});
    case kLShoulder:
    case kRShoulder:
    case kLElbow:
    case kRElbow:
      // Underside of the arm, towards the body and a little back.
      return normalized(Vec3{-side(joint), -1, -0.5});
    case kLWrist:
    case kRWrist:
      return normalized(Vec3{-side(joint), -0.5, 0});
    case kLHip:
    case kRHip:
    case kLKnee:
    case kRKnee:
      // Inside of the leg, a little back.
      return normalized(Vec3{-side(joint), 0, -0.5});
    case kLAnkle:
    case kRAnkle:
      return normalized(Vec3{-0.5 * side(joint), -1, 0});
    default:
      return back;
  }
}

}  // namespace

Status validate_template(const Template& tmpl) {
  const TriangleMesh& mesh = tmpl.mesh;
  const std::string who = absl::StrCat("template '", tmpl.name, "': ");
  auto fail = [&](const std::string& what) {
    return absl::InvalidArgumentError(absl::StrCat(who, what));
  };
  if (const Status s = validate_mesh(mesh); !s.ok()) return fail(std::string(s.message()));
  const int32_t n = mesh.vertex_count();

  if (mesh.normals.size() != mesh.positions.size())
    return fail(absl::StrCat(mesh.normals.size(), " normals for ", n, " vertices"));
  for (int32_t i = 0; i < n; ++i)
    if (!is_finite(mesh.normals[i]) || std::abs(norm(mesh.normals[i]) - 1) > 1e-3)
      return fail(absl::StrCat("normal of vertex ", i, " is not unit length"));

  const TopologyReport topo = analyze_topology(mesh);
  if (topo.boundary_edge_count > 0)
    return fail(absl::StrCat("the mesh is open: ", topo.boundary_edge_count, " boundary edges in ",
                             topo.boundary_loop_count, " holes"));
  if (!topo.manifold())
    return fail(absl::StrCat("the mesh is not manifold: ", topo.non_manifold_edge_count,
                             " non-manifold edges, ", topo.non_manifold_vertex_count,
                             " non-manifold vertices"));
  if (!topo.consistently_oriented())
    return fail(absl::StrCat(topo.inconsistent_orientation_edge_count,
                             " edges between inconsistently oriented faces"));
  if (topo.isolated_vertex_count > 0)
    return fail(absl::StrCat(topo.isolated_vertex_count, " vertices belong to no face"));
  if (topo.component_count != 1)
    return fail(absl::StrCat("the mesh has ", topo.component_count, " components, not 1"));
  if (topo.genus != 0) return fail(absl::StrCat("the mesh has genus ", topo.genus, ", not 0"));

  if (mesh.skin.size() != mesh.positions.size())
    return fail(absl::StrCat(mesh.skin.size(), " skin entries for ", n, " vertices"));
  for (int32_t i = 0; i < n; ++i) {
    const SkinInfluences& s = mesh.skin[i];
    double sum = 0;
    for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
      if (!std::isfinite(s.weight[k]) || s.weight[k] < 0)
        return fail(absl::StrCat("vertex ", i, " has a negative or non-finite skin weight"));
      if (s.weight[k] > 0 && (s.bone[k] < 0 || s.bone[k] >= kJointCount))
        return fail(absl::StrCat("vertex ", i, " is weighted to bone ", s.bone[k], ", outside [0, ",
                                 static_cast<int>(kJointCount), ")"));
      sum += s.weight[k];
    }
    if (std::abs(sum - 1) > 1e-4)
      return fail(absl::StrCat("skin weights of vertex ", i, " sum to ", sum, ", not 1"));
  }

  if (!mesh.has_uvs()) return fail("the mesh has no UV chart");
  if (mesh.uv_faces.size() != mesh.faces.size())
    return fail(absl::StrCat(mesh.uv_faces.size(), " UV faces for ", mesh.faces.size(), " faces"));
  for (size_t f = 0; f < mesh.uv_faces.size(); ++f)
    for (int32_t u : mesh.uv_faces[f])
      if (u < 0 || u >= static_cast<int32_t>(mesh.uvs.size()))
        return fail(absl::StrCat("UV face ", f, " refers to UV ", u, " of ", mesh.uvs.size()));
  for (size_t i = 0; i < mesh.uvs.size(); ++i) {
    const Vec2 uv = mesh.uvs[i];
    if (!(uv.x >= 0 && uv.x <= 1 && uv.y >= 0 && uv.y <= 1))
      return fail(absl::StrCat("UV ", i, " (", uv.x, ", ", uv.y, ") is outside [0,1]^2"));
  }
  const UvChartStats uv = uv_chart_stats(mesh);
  if (uv.chart_count != 1)
    return fail(absl::StrCat("the UV layout has ", uv.chart_count, " charts, not 1"));
  if (uv.flipped_triangles != 0)
    return fail(absl::StrCat("the UV chart has ", uv.flipped_triangles, " flipped triangles"));
  if (uv.boundary_crossings != 0)
    return fail(absl::StrCat("the UV chart overlaps itself (", uv.boundary_crossings,
                             " crossing boundary edge pairs)"));

  if (const Status s = validate_skeleton(tmpl.skeleton); !s.ok())
    return fail(absl::StrCat("skeleton: ", std::string(s.message())));
  std::set<std::string> site_names;
  for (const SiteSpec& site : tmpl.skeleton.sites) {
    if (!site_names.insert(site.name).second)
      return fail(absl::StrCat("site '", site.name, "' is defined twice"));
    if (site.joint < 0 || site.joint >= kJointCount || !is_finite(site.rest_position))
      return fail(absl::StrCat("site '", site.name, "' has an invalid joint or position"));
  }

  std::set<std::string> defined;
  for (const LandmarkDefinition& def : tmpl.landmarks) {
    if (!find_landmark(def.name))
      return fail(absl::StrCat("unknown landmark name '", def.name, "'"));
    if (!defined.insert(def.name).second)
      return fail(absl::StrCat("landmark '", def.name, "' is defined twice"));
    switch (def.kind) {
      case LandmarkDefinition::Kind::kJoint:
        if (def.index < 0 || def.index >= kJointCount)
          return fail(absl::StrCat("landmark '", def.name, "' refers to joint ", def.index));
        break;
      case LandmarkDefinition::Kind::kSite:
        if (def.index < 0 || def.index >= static_cast<int>(tmpl.skeleton.sites.size()))
          return fail(absl::StrCat("landmark '", def.name, "' refers to site ", def.index, " of ",
                                   tmpl.skeleton.sites.size()));
        break;
      case LandmarkDefinition::Kind::kSurface: {
        if (def.face < 0 || def.face >= mesh.face_count())
          return fail(absl::StrCat("landmark '", def.name, "' refers to face ", def.face, " of ",
                                   mesh.face_count()));
        const Vec3 b = def.barycentric;
        if (!is_finite(b) || b.x < -1e-9 || b.y < -1e-9 || b.z < -1e-9 ||
            std::abs(b.x + b.y + b.z - 1) > 1e-6)
          return fail(absl::StrCat("landmark '", def.name,
                                   "' has barycentric weights that are not >= 0 summing to 1"));
        break;
      }
    }
  }
  for (const LandmarkInfo& info : landmark_vocabulary())
    if (!defined.count(std::string(info.name)))
      return fail(absl::StrCat("landmark '", std::string(info.name), "' is not defined"));
  return absl::OkStatus();
}

Vec3 landmark_rest_position(const Template& tmpl, const LandmarkDefinition& def) {
  switch (def.kind) {
    case LandmarkDefinition::Kind::kJoint:
      if (def.index >= 0 && def.index < kJointCount)
        return tmpl.skeleton.joints[def.index].rest_position;
      break;
    case LandmarkDefinition::Kind::kSite:
      if (def.index >= 0 && def.index < static_cast<int>(tmpl.skeleton.sites.size()))
        return tmpl.skeleton.sites[def.index].rest_position;
      break;
    case LandmarkDefinition::Kind::kSurface:
      if (def.face >= 0 && def.face < tmpl.mesh.face_count()) {
        const Face& f = tmpl.mesh.faces[def.face];
        return def.barycentric.x * tmpl.mesh.positions[f[0]] +
               def.barycentric.y * tmpl.mesh.positions[f[1]] +
               def.barycentric.z * tmpl.mesh.positions[f[2]];
      }
      break;
  }
  return Vec3{};
}

StatusOr<std::vector<Edge>> humanoid_seams(const Template& tmpl) {
  const TriangleMesh& mesh = tmpl.mesh;
  const Skeleton& sk = tmpl.skeleton;
  if (mesh.vertex_count() == 0) return absl::InvalidArgumentError("humanoid_seams: empty mesh");
  if (mesh.skin.size() != mesh.positions.size())
    return absl::FailedPreconditionError("humanoid_seams: the mesh needs skin weights");
  std::array<int32_t, 5> tips{};
  const char* names[5] = {"head_top", "l_toe_tip", "r_toe_tip", "l_hand_tip", "r_hand_tip"};
  for (int i = 0; i < 5; ++i) {
    const int s = site_index(sk, names[i]);
    if (s < 0)
      return absl::FailedPreconditionError(
          absl::StrCat("humanoid_seams: the skeleton has no site '", names[i], "'"));
    tips[i] = nearest_vertex(mesh, sk.sites[s].rest_position);
  }
  // The crotch: the lowest vertex near the mid-sagittal plane below the pelvis. In the rest
  // pose the legs are apart, so nothing else lies there.
  const Vec3 root = sk.joints[kRoot].rest_position;
  const double half_gap =
      0.25 * std::abs(sk.joints[kLHip].rest_position.x - sk.joints[kRHip].rest_position.x);
  int32_t crotch = -1;
  for (int32_t i = 0; i < mesh.vertex_count(); ++i) {
    const Vec3 p = mesh.positions[i];
    if (std::abs(p.x - root.x) > half_gap || p.y > root.y) continue;
    if (crotch < 0 || p.y < mesh.positions[crotch].y) crotch = i;
  }
  if (crotch < 0)
    return absl::FailedPreconditionError("humanoid_seams: no surface between the hips");

  const std::vector<Vec3> normals =
      mesh.has_normals() ? mesh.normals : area_weighted_vertex_normals(mesh);
  std::vector<double> penalty(mesh.positions.size());
  for (size_t i = 0; i < penalty.size(); ++i) {
    Vec3 preferred{};
    for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k)
      if (mesh.skin[i].weight[k] > 0 && mesh.skin[i].bone[k] >= 0 &&
          mesh.skin[i].bone[k] < kJointCount)
        preferred += mesh.skin[i].weight[k] * hidden_side(mesh.skin[i].bone[k]);
    preferred = normalized(preferred);
    penalty[i] = std::clamp(0.5 * (1 - dot(normals[i], preferred)), 0.0, 1.0);
  }
  return seam_tree(mesh, {tips[0], crotch}, {tips[1], tips[2], tips[3], tips[4]}, penalty);
}

StatusOr<PeltReport> apply_humanoid_pelt_uv(Template* tmpl, const PeltSettings& settings) {
  SCANRIG_ASSIGN_OR_RETURN(std::vector<Edge> seams, humanoid_seams(*tmpl));
  StatusOr<PeltReport> report = pelt_uv(&tmpl->mesh, seams, settings);
  if (!report.ok()) return annotate(report.status(), "pelt UV of template '" + tmpl->name + "'");
  return report;
}

}  // namespace scanrig
