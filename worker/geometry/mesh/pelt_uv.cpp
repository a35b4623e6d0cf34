#include "mesh/pelt_uv.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <numeric>
#include <queue>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <utility>

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseLU>

#include "absl/strings/str_cat.h"
#include "core/stopwatch.h"

#include "mesh/pelt_uv_detail.h"

namespace scanrig {

using namespace pelt_detail;

namespace {

// Rotates the chart to the smallest square bounding box and fits it into [m, 1-m]^2.
void pack_unit_square(const std::vector<int32_t>& boundary_loop, double margin,
                      std::vector<Vec2>* uv) {
  double best_side = std::numeric_limits<double>::infinity(), best_angle = 0;
  for (int deg = 0; deg < 180; ++deg) {
    const double a = deg * kPi / 180, c = std::cos(a), s = std::sin(a);
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (int32_t v : boundary_loop) {
      const Vec2 p = (*uv)[v];
      const double x = c * p.x - s * p.y, y = s * p.x + c * p.y;
      x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
    }
    const double side = std::max(x1 - x0, y1 - y0);
    if (side < best_side) best_side = side, best_angle = a;
  }
  const double c = std::cos(best_angle), s = std::sin(best_angle);
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (Vec2& p : *uv) {
    p = {c * p.x - s * p.y, s * p.x + c * p.y};
    x0 = std::min(x0, p.x), x1 = std::max(x1, p.x), y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
  }
  const double scale = (1 - 2 * margin) / std::max(x1 - x0, y1 - y0);
  const Vec2 centre{0.5 * (x0 + x1), 0.5 * (y0 + y1)};
  for (Vec2& p : *uv) p = Vec2{0.5, 0.5} + scale * (p - centre);
}

}  // namespace

Status PeltSettings::validate() const {
  if (arap_iterations < 0)
    return absl::InvalidArgumentError("PeltSettings.arap_iterations must be >= 0");
  if (!(arap_relative_tolerance >= 0))
    return absl::InvalidArgumentError("PeltSettings.arap_relative_tolerance must be >= 0");
  if (!(min_step > 0 && min_step <= 1))
    return absl::InvalidArgumentError("PeltSettings.min_step must be in (0, 1]");
  if (refine_iterations < 0)
    return absl::InvalidArgumentError("PeltSettings.refine_iterations must be >= 0");
  if (!(refine_relative_tolerance >= 0))
    return absl::InvalidArgumentError("PeltSettings.refine_relative_tolerance must be >= 0");
  if (!(boundary_barrier_fraction >= 0 && boundary_barrier_fraction <= 10))
    return absl::InvalidArgumentError("PeltSettings.boundary_barrier_fraction must be in [0, 10]");
  if (!(margin >= 0 && margin < 0.25))
    return absl::InvalidArgumentError("PeltSettings.margin must be in [0, 0.25)");
  return absl::OkStatus();
}

StatusOr<PeltReport> flatten_disk(const TriangleMesh& mesh, const CutMesh& cut,
                                  std::vector<Vec2>* uvs, const PeltSettings& settings) {
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  const Stopwatch watch;
  if (cut.uv_faces.size() != mesh.faces.size() || cut.boundary_loop.size() < 3)
    return absl::InvalidArgumentError("flatten_disk: the cut does not match the mesh");
  const std::vector<Triangle2> tris = local_triangles(mesh);
  const std::vector<Edge> boundary = uv_boundary_edges(cut.uv_faces);

  struct Candidate {
    std::string method;
    ArapResult arap;
    UvChartStats stats;
    int refine_iterations = 0;
    std::string refine_termination = "not run";
    int crossing_backtracks = 0;
  };
  std::vector<Candidate> candidates;
  std::string notes;
  auto try_start = [&](const std::string& name, StatusOr<std::vector<Vec2>> init) -> Status {
    if (!init.ok()) {
      notes += name + ": " + std::string(init.status().message()) + "; ";
      return absl::OkStatus();
    }
    std::vector<Vec2> uv = *std::move(init);
    // A start mirrored by the solver would make every face look flipped.
    double total = 0;
    for (const Face& f : cut.uv_faces) total += signed_area(uv[f[0]], uv[f[1]], uv[f[2]]);
    if (total < 0)
      for (Vec2& p : uv) p.x = -p.x;
    if (!injective(uv, cut, boundary))
      notes +=
          absl::StrCat(name, " start is not injective (", count_flips(uv, cut.uv_faces), " flips, ",
                       count_boundary_crossings(uv, boundary), " boundary crossings); ");
    // Guarded ARAP never adds a flip but can stall against a near-degenerate triangle; plain
    // ARAP often unfolds a start's flips and overlaps. Both keep their best injective iterate.
    for (const bool guard : {true, false}) {
      const std::string label = name + (guard ? "+arap" : "+arap(unguarded)");
      SCANRIG_ASSIGN_OR_RETURN(ArapResult r, arap(tris, cut, uv, settings, guard));
      if (r.final_crossings > 0)
        notes += absl::StrCat(label, " ends with ", r.final_crossings, " boundary crossings after ",
                              r.iterations, " iterations (kept ", r.best_iteration, "); ");
      if (!r.valid) {
        notes += label + " found no injective iterate; ";
        continue;
      }
      Candidate c{label, std::move(r), {}, 0, "not run", 0};
      c.stats = chart_stats(tris, c.arap.uv, cut.uv_faces);
      candidates.push_back(std::move(c));
    }
    return absl::OkStatus();
  };
  SCANRIG_RETURN_IF_ERROR(try_start("lscm", lscm(mesh, cut, tris)));
  SCANRIG_RETURN_IF_ERROR(try_start("tutte", tutte(mesh, cut)));
  if (candidates.empty())
    return absl::InternalError("flatten_disk: no injective parameterisation (" + notes + ")");
  // Each injective ARAP result is refined by the injectivity-preserving symmetric Dirichlet
  // minimisation, which removes the concentrated stretch ARAP leaves (ARAP does not penalise
  // a collapsing triangle more than a stretched one).
  for (Candidate& c : candidates) {
    if (settings.refine_iterations == 0) break;
    StatusOr<RefineResult> r = symmetric_dirichlet(tris, cut, c.arap.uv, settings);
    if (!r.ok()) {
      notes += c.method + " refinement: " + std::string(r.status().message()) + "; ";
      continue;
    }
    UvChartStats stats = chart_stats(tris, r->uv, cut.uv_faces);
    if (stats.flipped_triangles != 0 || stats.boundary_crossings != 0) {
      notes += c.method + " refinement is not injective; ";
      continue;
    }
    c.method += "+sd";
    c.arap.uv = std::move(r->uv);
    c.refine_iterations = r->iterations;
    c.refine_termination = r->termination;
    c.crossing_backtracks = r->crossing_backtracks;
    c.stats = stats;
  }
  const Candidate* best = &candidates[0];
  for (const Candidate& c : candidates)
    if (c.stats.mean_stretch < best->stats.mean_stretch) best = &c;

  *uvs = best->arap.uv;
  pack_unit_square(cut.boundary_loop, settings.margin, uvs);
  PeltReport report;
  report.method = best->method;
  report.arap_iterations = best->arap.iterations;
  report.guarded_steps = best->arap.guarded_steps;
  report.best_iteration = best->arap.best_iteration;
  report.notes = notes;
  report.termination = best->arap.termination;
  report.arap_energy = best->arap.energy;
  report.refine_iterations = best->refine_iterations;
  report.refine_termination = best->refine_termination;
  report.crossing_backtracks = best->crossing_backtracks;
  report.stats = chart_stats(tris, *uvs, cut.uv_faces);
  report.seconds = watch.seconds();
  if (report.stats.flipped_triangles != 0 || report.stats.boundary_crossings != 0)
    return absl::InternalError("flatten_disk: the packed chart is not injective");
  return report;
}

StatusOr<PeltReport> pelt_uv(TriangleMesh* mesh, const std::vector<Edge>& seams,
                             const PeltSettings& settings) {
  SCANRIG_ASSIGN_OR_RETURN(CutMesh cut, cut_along_seams(*mesh, seams));
  std::vector<Vec2> uvs;
  SCANRIG_ASSIGN_OR_RETURN(PeltReport report, flatten_disk(*mesh, cut, &uvs, settings));
  mesh->uvs = std::move(uvs);
  mesh->uv_faces = std::move(cut.uv_faces);
  return report;
}

UvChartStats uv_chart_stats(const TriangleMesh& mesh) {
  if (!mesh.has_uvs() || mesh.uv_faces.size() != mesh.faces.size()) return {};
  for (const Face& f : mesh.uv_faces)
    for (int32_t i : f)
      if (i < 0 || i >= static_cast<int32_t>(mesh.uvs.size())) return {};
  return chart_stats(local_triangles(mesh), mesh.uvs, mesh.uv_faces);
}

}  // namespace scanrig
