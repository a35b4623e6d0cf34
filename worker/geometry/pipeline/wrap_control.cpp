// The wrap rigged from the fitted body (pipeline/wrap_control.h).
#include "pipeline/wrap_control.h"

#include <algorithm>
#include <array>
#include <map>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "animate/animate_result.h"
#include "core/stopwatch.h"
#include "map/displacement_image.h"
#include "mesh/normals.h"
#include "mesh/topology.h"
#include "mesh/wrap.h"
#include "metrics/closest_point_index.h"

namespace scanrig {
namespace {

// Averaging rounds of the transferred influences over the wrap's edges.
constexpr int kSkinSmoothingRounds = 6;

using Influences = std::map<int32_t, double>;

SkinInfluences strongest_four(const Influences& in) {
  std::vector<std::pair<double, int32_t>> sorted;
  for (const auto& [bone, w] : in) sorted.push_back({w, bone});
  std::sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : a.second < b.second;
  });
  SkinInfluences s;
  double sum = 0;
  for (int k = 0; k < SkinInfluences::kMaxInfluences && k < static_cast<int>(sorted.size()); ++k) {
    sum += sorted[k].first;
  }
  for (int k = 0; k < SkinInfluences::kMaxInfluences && k < static_cast<int>(sorted.size()); ++k) {
    s.bone[k] = sorted[k].second;
    s.weight[k] = sorted[k].first / sum;
  }
  return s;
}

void add(Influences& to, const SkinInfluences& s, double scale) {
  for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
    if (s.weight[k] > 0) to[s.bone[k]] += scale * s.weight[k];
  }
}

// The closest point of `from` (a skinned mesh) to every vertex of `to`, its influences blended
// by the barycentrics, then averaged with the neighbours' kSkinSmoothingRounds times.
StatusOr<std::vector<SkinInfluences>> transfer_skin(const TriangleMesh& from,
                                                    const TriangleMesh& to) {
  SCANRIG_ASSIGN_OR_RETURN(const ClosestPointIndex index, ClosestPointIndex::build(from));
  std::vector<SkinInfluences> skin(to.vertex_count());
  for (size_t v = 0; v < skin.size(); ++v) {
    const SurfaceHit hit = index.closest(to.positions[v]);
    Influences blend;
    const Face& f = from.faces[hit.face];
    for (int c = 0; c < 3; ++c) add(blend, from.skin[f[c]], hit.barycentric[c]);
    skin[v] = strongest_four(blend);
  }
  std::vector<std::vector<int32_t>> neighbours(to.vertex_count());
  for (const Edge& e : unique_edges(to)) {
    neighbours[e[0]].push_back(e[1]);
    neighbours[e[1]].push_back(e[0]);
  }
  for (int round = 0; round < kSkinSmoothingRounds; ++round) {
    std::vector<SkinInfluences> next(skin.size());
    for (size_t v = 0; v < skin.size(); ++v) {
      Influences blend;
      add(blend, skin[v], 1.0);
      for (const int32_t w : neighbours[v]) add(blend, skin[w], 1.0 / neighbours[v].size());
      next[v] = strongest_four(blend);
    }
    skin = std::move(next);
  }
  return skin;
}

// The body's landmarks on the wrap: joints and sites as they are, surface points at the
// closest point of the rest wrap to where they are on the rest body.
StatusOr<std::vector<LandmarkDefinition>> wrap_landmarks(const Template& body,
                                                         const TriangleMesh& rest_wrap) {
  SCANRIG_ASSIGN_OR_RETURN(const ClosestPointIndex index, ClosestPointIndex::build(rest_wrap));
  std::vector<LandmarkDefinition> out;
  for (LandmarkDefinition d : body.landmarks) {
    if (d.kind == LandmarkDefinition::Kind::kSurface) {
      const SurfaceHit hit = index.closest(landmark_rest_position(body, d));
      d.face = hit.face;
      d.barycentric = hit.barycentric;
    }
    out.push_back(d);
  }
  return out;
}

}  // namespace

StatusOr<WrapControl> wrap_control(const Template& body, const Pose& pose,
                                   const TriangleMesh& fitted_body, const TriangleMesh& scan,
                                   const GarmentChoiceSettings& settings) {
  Stopwatch watch;
  WrapControl out;
  WrapSettings ws;
  ws.voxel_m = settings.wrap_voxel_m;
  ws.closing_radius_m = settings.wrap_closing_radius_m;
  ws.lift_m = settings.wrap_lift_m;
  ws.target_vertices = settings.wrap_vertices;
  WrapReport wrap_report;
  SCANRIG_ASSIGN_OR_RETURN(TriangleMesh posed, wrap_scan(scan, ws, &wrap_report));
  out.genus = wrap_report.genus;
  out.wrap_seconds = watch.lap();
  if (wrap_report.genus != 0) {
    // A larger radius does not reliably help: on the dancing girl, genus 4 at 3 cm, 2 at 5 cm
    // and 8 at 8 cm (closing more concavities opens other tunnels).
    return absl::FailedPreconditionError(absl::StrCat(
        "the wrap has genus ", wrap_report.genus,
        " (handles where an arm or a fold makes a loop; the pelt chart needs genus 0)"));
  }
  if (!fitted_body.has_skin()) {
    // The fitted mesh is the template's topology; its skin is the template's.
    return absl::FailedPreconditionError("wrap: the fitted body has no skin");
  }
  SCANRIG_ASSIGN_OR_RETURN(posed.skin, transfer_skin(fitted_body, posed));

  Template wrap;
  wrap.name = body.name + "_wrap";
  wrap.skeleton = body.skeleton;
  wrap.mesh = posed;  // unposed below; make_animatable_result reads its skin and topology
  SCANRIG_ASSIGN_OR_RETURN(AnimatableResult rest,
                           make_animatable_result(wrap, posed, pose, DisplacementImage{}));
  out.unpose_residual_m = rest.unpose_residual_m;
  wrap.mesh = std::move(rest.rest_control);
  SCANRIG_RETURN_IF_ERROR(apply_humanoid_pelt_uv(&wrap).status());
  SCANRIG_ASSIGN_OR_RETURN(wrap.landmarks, wrap_landmarks(body, wrap.mesh));
  wrap.provenance = absl::StrCat(
      "scanrig wrap of the scan (closing radius ", settings.wrap_closing_radius_m, " m, grid ",
      wrap_report.voxel_m, " m, lift ", settings.wrap_lift_m, " m), skinned from ", body.name);
  SCANRIG_RETURN_IF_ERROR(validate_template(wrap));

  posed.uvs = wrap.mesh.uvs;
  posed.uv_faces = wrap.mesh.uv_faces;
  posed.skin = wrap.mesh.skin;
  compute_vertex_normals(posed);
  out.posed = std::move(posed);
  out.tmpl = std::move(wrap);
  out.rig_seconds = watch.lap();
  return out;
}

}  // namespace scanrig
