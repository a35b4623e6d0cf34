#include "pipeline/run.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/file_io.h"
#include "core/percentile.h"
#include "core/stopwatch.h"
#include "fit/fit.h"
#include "imageio/image_file.h"
#include "io/mesh_file.h"
#include "io/scan_extent.h"
#include "map/image_io.h"
#include "map/map_scan.h"
#include "map/residual_layer.h"
#include "map/vector_displacement.h"
#include "mesh/regions.h"
#include "metrics/closest_point_index.h"
#include "metrics/surface_distance.h"
#include "model/landmarks.h"
#include "model/template.h"
#include "model/template_cache.h"
#include "pipeline/export.h"
#include "pipeline/garment_choice.h"
#include "pipeline/report_json.h"
#include "pipeline/settings.h"
#include "pipeline/verdict.h"
#include "pipeline/wrap_control.h"
#include "reconstruct/reconstruct.h"
#include "register/register.h"

namespace scanrig {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

// Artifacts written on a thread of their own while the next stage computes (PNG and EXR
// compression, PLY formatting), in order of submission. Each task owns what it writes. wait()
// before anything reads a file back and before the job is reported done.
//
//   BackgroundWrites writes;
//   writes.add([mesh = std::move(mesh)] { return write_mesh("level4.ply", mesh); });
//   SCANRIG_RETURN_IF_ERROR(writes.wait());  // the first failure, if any
class BackgroundWrites {
 public:
  BackgroundWrites() : thread_([this] { loop(); }) {}
  ~BackgroundWrites() {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      closing_ = true;
    }
    changed_.notify_all();
    thread_.join();
  }

  void add(std::function<Status()> write) {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      queue_.push_back(std::move(write));
    }
    changed_.notify_all();
  }

  Status wait() {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [&] { return queue_.empty() && !busy_; });
    Status s = first_error_;
    first_error_ = absl::OkStatus();
    return s;
  }

 private:
  void loop() {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      changed_.wait(lock, [&] { return closing_ || !queue_.empty(); });
      if (queue_.empty()) return;  // closing, nothing left
      std::function<Status()> write = std::move(queue_.front());
      queue_.pop_front();
      busy_ = true;
      lock.unlock();
      Status s = write();
      lock.lock();
      busy_ = false;
      if (first_error_.ok() && !s.ok()) first_error_ = s;
      changed_.notify_all();
    }
  }

  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<std::function<Status()>> queue_;
  bool busy_ = false;
  bool closing_ = false;
  Status first_error_;
  std::thread thread_;  // last: started once the members above exist
};

// The output folder: every artifact is recorded, and report.json is rewritten after each stage
// (to a temporary name, then renamed) so a reader never sees half a report.
class OutputDir {
 public:
  explicit OutputDir(fs::path dir) : dir_(std::move(dir)) {}

  Status create() {
    std::error_code ec;
    fs::create_directories(dir_, ec);
    if (ec) {
      return absl::InternalError(
          absl::StrCat("cannot create output folder ", dir_.string(), ": ", ec.message()));
    }
    return absl::OkStatus();
  }

  fs::path path(const std::string& name) const { return dir_ / name; }

  void record(const std::string& name) {
    if (std::find(artifacts_.begin(), artifacts_.end(), name) == artifacts_.end()) {
      artifacts_.push_back(name);
    }
  }

  Status write_mesh_artifact(const std::string& name, const TriangleMesh& mesh) {
    SCANRIG_RETURN_IF_ERROR(write_mesh(path(name), mesh));
    record(name);
    return absl::OkStatus();
  }

  /// The same on `writes`' thread; the mesh is the task's own.
  void write_mesh_later(BackgroundWrites& writes, const std::string& name, TriangleMesh mesh) {
    record(name);
    writes.add([file = path(name), mesh = std::move(mesh)] { return write_mesh(file, mesh); });
  }

  Status write_text(const std::string& name, const std::string& text) {
    SCANRIG_RETURN_IF_ERROR(write_file_atomically(path(name).string(), text));
    record(name);
    return absl::OkStatus();
  }

  std::vector<std::string> artifacts() const {
    std::vector<std::string> out = {"report.json"};
    for (const std::string& a : artifacts_) {
      if (a != "report.json") out.push_back(a);
    }
    return out;
  }

 private:
  fs::path dir_;
  std::vector<std::string> artifacts_;
};

// One row of the paper's Tables 1-2.
struct LevelRow {
  std::string level;  // "L0".."L4", "adaptive"
  int64_t vertices = 0;
  int64_t triangles = 0;
  MetricReport metrics;
};

std::string format_table(const std::vector<LevelRow>& rows, double quantisation_error_m) {
  std::string out;
  out += absl::StrCat("  level      vertices  triangles   mean mm    RMS mm    max mm",
                      "    obs mean   obs RMS  holes %",
                      "   back mean  back RMS  back max   cover 1mm  cover 5mm   +-%\n");
  for (const LevelRow& r : rows) {
    const DirectionalDistance& f = r.metrics.forward;
    const DirectionalDistance& b = r.metrics.backward;
    const DirectionalDistance& o = r.metrics.forward_observed;
    // The largest sampling bound of the four means and RMS, relative to its figure.
    auto rel = [](double bound, double value) { return value > 0 ? bound / value : 0.0; };
    const double bound = std::max({rel(f.mean_bound_m, f.mean_m), rel(f.rms_bound_m, f.rms_m),
                                   rel(b.mean_bound_m, b.mean_m), rel(b.rms_bound_m, b.rms_m)});
    char line[320];
    std::snprintf(line, sizeof(line),
                  "  %-9s %9lld  %9lld  %8.3f  %8.3f  %8.3f    %8.3f  %8.3f  %5.2f %%"
                  "    %8.3f  %8.3f  %8.3f    %7.2f %%  %7.2f %%  %4.2f\n",
                  r.level.c_str(), static_cast<long long>(r.vertices),
                  static_cast<long long>(r.triangles), 1e3 * f.mean_m, 1e3 * f.rms_m, 1e3 * f.max_m,
                  1e3 * o.mean_m, 1e3 * o.rms_m, 100 * f.over_holes_fraction, 1e3 * b.mean_m,
                  1e3 * b.rms_m, 1e3 * b.max_m, 100 * b.within_1mm_fraction,
                  100 * b.within_5mm_fraction, 100 * bound);
    out += line;
  }
  char e[128];
  std::snprintf(e, sizeof(e), "  quantisation error e = %.4f mm (16-bit map)\n",
                1e3 * quantisation_error_m);
  out += e;
  out +=
      "  obs: reconstruction -> scan where the scan has surface, without the share of the\n"
      "  reconstruction over the scan's holes (holes %: its closest scan point is on the scan's\n"
      "  boundary)\n";
  out += "  +-%: the largest sampling bound of the means and RMS (3 standard errors), relative\n";
  // The scan's error by region, where the scan says which part is which.
  for (const LevelRow& r : rows) {
    if (r.metrics.backward_by_region.empty()) continue;
    std::string line = absl::StrCat("  ", r.level, " scan -> reconstruction by region:");
    for (const RegionDistance& d : r.metrics.backward_by_region) {
      char part[160];
      std::snprintf(part, sizeof(part),
                    "  %s (%.1f %% of the area) mean %.3f RMS %.3f mm, %.2f %% within 1 mm",
                    std::string(region_name(d.region)).c_str(), 100 * d.area_fraction,
                    1e3 * d.backward.mean_m, 1e3 * d.backward.rms_m,
                    100 * d.backward.within_1mm_fraction);
      line += part;
    }
    out += line + "\n";
  }
  return out;
}

json level_json(const LevelRow& r, double unmapped_area_fraction) {
  return {{"level", r.level},
          {"vertices", r.vertices},
          {"triangles", r.triangles},
          {"coverage_1mm", r.metrics.backward.within_1mm_fraction},
          {"coverage_5mm", r.metrics.backward.within_5mm_fraction},
          {"unmapped_area_fraction", unmapped_area_fraction},
          {"metrics", to_json(r.metrics)}};
}

// `level` and `layer` as one mesh (positions and triangles only), as the metrics see them.
TriangleMesh with_layer(const TriangleMesh& level, const TriangleMesh& layer) {
  TriangleMesh out;
  out.positions = level.positions;
  out.faces = level.faces;
  const int32_t base = out.vertex_count();
  out.positions.insert(out.positions.end(), layer.positions.begin(), layer.positions.end());
  for (const Face& f : layer.faces) out.faces.push_back({base + f[0], base + f[1], base + f[2]});
  return out;
}

// The control model through register, fit and map once more: the garment variant's pass.
struct ControlPass {
  RegisterResult registered;
  FitResult fitted;
  MapResult mapped;
  ResidualLayer residual;
};

// The fold guard keeps at least a fraction of the template's smallest angle (the registered
// mesh's can be lower where a bent joint squeezed triangles), unless the request says otherwise.
FitSettings fit_settings_for(const Template& tmpl, const FitSettings& requested) {
  FitSettings s = requested;
  if (s.reference_min_angle_deg == 0) {
    s.reference_min_angle_deg = measure_mesh_quality(tmpl.mesh, tmpl.mesh).min_angle_deg;
  }
  return s;
}

// Fit and map a registered control mesh (pass.registered set).
Status fit_and_map(const Template& tmpl, const TriangleMesh& scan, const PointCloud& points,
                   const PipelineSettings& settings, const StageControl& control,
                   ControlPass& pass) {
  SCANRIG_ASSIGN_OR_RETURN(pass.fitted, fit(pass.registered.mesh, points,
                                            fit_settings_for(tmpl, settings.fit), control));
  SCANRIG_ASSIGN_OR_RETURN(pass.mapped, map_scan(pass.fitted.mesh, scan, settings.map, control));
  SCANRIG_ASSIGN_OR_RETURN(
      pass.residual, extract_residual_layer(scan, pass.mapped.scan_coordinates, pass.fitted.mesh,
                                            settings.residual));
  return absl::OkStatus();
}

StatusOr<ControlPass> register_fit_and_map(const Template& tmpl, const LandmarkSet& landmarks,
                                           const TriangleMesh& scan, const PointCloud& points,
                                           const PipelineSettings& settings,
                                           const StageControl& control) {
  ControlPass pass;
  RegisterScan register_scan;
  register_scan.mesh = &scan;
  SCANRIG_ASSIGN_OR_RETURN(pass.registered, register_to_landmarks(tmpl, landmarks, register_scan,
                                                                  settings.registration, control));
  SCANRIG_RETURN_IF_ERROR(fit_and_map(tmpl, scan, points, settings, control, pass));
  return pass;
}

// A variant's garments as the report names them: "robe", "web_l", "web_r", joined by "+".
std::string garment_kind(const MannequinShape& shape, bool wrap = false) {
  if (wrap) return "wrap";
  std::vector<std::string> garments;
  if (shape.robe_hem_height_m > 0) garments.push_back("robe");
  if (shape.arm_web_reach[0] > 0) garments.push_back("web_l");
  if (shape.arm_web_reach[1] > 0) garments.push_back("web_r");
  return absl::StrJoin(garments, "+");
}

bool stops_after(const PipelineRequest& request, const std::string& stage) {
  return request.last_stage == stage;
}

// Whether the run gets as far as `stage` (it stops after request.last_stage, if one is set).
bool reaches(const PipelineRequest& request, const std::string& stage) {
  if (request.last_stage.empty()) return true;
  const std::vector<std::string>& stages = pipeline_stages();
  return std::find(stages.begin(), stages.end(), stage) <=
         std::find(stages.begin(), stages.end(), request.last_stage);
}

}  // namespace

const std::vector<std::string>& pipeline_stages() {
  static const std::vector<std::string> stages = {"decode",      "register", "fit",   "map",
                                                  "reconstruct", "evaluate", "export"};
  return stages;
}

StatusOr<PipelineOutcome> run_pipeline(const PipelineRequest& request,
                                       const StageControl& control) {
  const Stopwatch total;
  if (request.out_dir.empty()) return absl::InvalidArgumentError("no output folder given");
  if (!request.last_stage.empty()) {
    const auto& stages = pipeline_stages();
    if (std::find(stages.begin(), stages.end(), request.last_stage) == stages.end()) {
      return absl::InvalidArgumentError(
          "unknown stage '" + request.last_stage +
          "' (decode, register, fit, map, reconstruct, evaluate, export)");
    }
  }
  PipelineSettings settings;
  SCANRIG_RETURN_IF_ERROR(apply_settings_json(request.settings_json, &settings));

  OutputDir out(request.out_dir);
  SCANRIG_RETURN_IF_ERROR(out.create());
  json report = {{"scanrig_version", "0.1.0"},
                 {"input",
                  {{"scan", fs::path(request.scan_path).filename().string()},
                   {"landmarks", fs::path(request.landmarks_path).filename().string()},
                   {"template", request.template_name}}},
                 {"settings", json::parse(settings_to_json(settings))},
                 {"stages", json::object()}};
  auto save_report = [&]() -> Status {
    report["total_seconds"] = total.seconds();
    return out.write_text("report.json", report.dump(2) + "\n");
  };
  std::string summary;
  // What the verdict judges, as far as the run got.
  const FitReport* judged_fit = nullptr;
  const MapReport* judged_map = nullptr;
  const MetricReport* judged_level = nullptr;
  int judged_level_index = -1;
  BackgroundWrites writes;
  auto finish = [&]() -> StatusOr<PipelineOutcome> {
    SCANRIG_RETURN_IF_ERROR(writes.wait());
    if (judged_fit) {
      const FitVerdict verdict =
          judge_fit(settings.verdict, *judged_fit, judged_map, judged_level, judged_level_index);
      report["poor_fit"] = verdict.poor_fit;
      report["poor_fit_reason"] = verdict.reason;
      report["verdict"] = to_json(verdict);
      summary +=
          verdict.poor_fit
              ? "verdict   POOR FIT: " + verdict.reason + "\n"
              : absl::StrCat("verdict   good fit",
                             verdict.level >= 0 ? absl::StrCat(" (judged at L", verdict.level, ")")
                                                : std::string(),
                             "\n");
    }
    SCANRIG_RETURN_IF_ERROR(save_report());
    return PipelineOutcome{out.artifacts(), summary,
                           report.contains("levels")
                               ? service::level_rows_from_json(report["levels"])
                               : std::vector<service::LevelReportRow>{}};
  };
  auto cancelled = [&]() { return absl::CancelledError("the job was cancelled"); };

  // The image plug-in loads while the scan is decoded, which starts no threads: loaded at the
  // first image write (the displacement map's, beside the evaluation), it held up every thread
  // the levels' evaluation started until it was in (~2 s at L0 on a busy machine). A plug-in
  // that fails to load fails the first write, as before.
  std::future<Status> image_plugin;
  if (reaches(request, "map")) image_plugin = std::async(std::launch::async, load_image_plugin);

  // ---- decode: scan, landmarks, template --------------------------------------------------
  control.report("decode", 0, "reading " + request.scan_path);
  Stopwatch decode_time;
  SCANRIG_ASSIGN_OR_RETURN(Scan scan, read_scan(request.scan_path));
  SCANRIG_ASSIGN_OR_RETURN(const ScanExtentReport extent, bound_scan_extent(scan, settings.extent));
  SCANRIG_ASSIGN_OR_RETURN(const LandmarkSet landmarks,
                           read_landmarks_file(request.landmarks_path));
  TemplateCacheReport template_cache;
  SCANRIG_ASSIGN_OR_RETURN(
      Template tmpl, load_template(request.template_name, request.makehuman_dir, &template_cache));
  report["stages"]["decode"] = {
      {"kind", scan.is_mesh() ? "mesh" : "point_cloud"},
      {"vertices", scan.vertex_count()},
      {"triangles", scan.is_mesh() ? scan.mesh.face_count() : 0},
      {"has_normals", scan.is_mesh() ? scan.mesh.has_normals() : scan.cloud.has_normals()},
      {"landmark_points", landmarks.points.size()},
      {"landmark_rays", landmarks.rays.size()},
      {"template", tmpl.name},
      {"template_vertices", tmpl.mesh.vertex_count()},
      {"template_triangles", tmpl.mesh.face_count()},
      {"template_cache", to_json(template_cache)},
      {"extent", to_json(extent)},
      {"seconds", decode_time.seconds()}};
  summary += absl::StrCat(
      "decode    ", scan.is_mesh() ? "mesh" : "point cloud", ", ", scan.vertex_count(), " vertices",
      scan.is_mesh() ? absl::StrCat(", ", scan.mesh.face_count(), " triangles") : "", "; template ",
      tmpl.name, " (", tmpl.mesh.vertex_count(), " vertices",
      template_cache.outcome.empty() ? "" : ", cache: " + template_cache.outcome, ")\n");
  if (extent.cut()) {
    summary +=
        absl::StrCat("          cut ", extent.far_outlier_vertices, " far outlier vertices (",
                     extent.removed_triangles, " triangles, ", extent.spurious_triangles,
                     " of them for an over-long edge) beyond the subject's ",
                     absl::SixDigits(extent.robust_radius_m), " m radius\n");
  }
  control.report("decode", 1);
  if (stops_after(request, "decode")) return finish();
  if (control.cancelled()) return cancelled();
  // The scan's side of the evaluation (its acceleration structure, area table and labels) needs
  // nothing but the scan: it is built on a thread of its own while register, fit and map run,
  // whose serial parts leave a core idle. The scan is not modified after decode.
  const bool evaluate_levels = scan.is_mesh() && reaches(request, "evaluate");
  std::future<StatusOr<SurfaceDistanceEvaluator>> to_scan_later;
  if (evaluate_levels) {
    to_scan_later = std::async(
        std::launch::async, [&mesh = scan.mesh] { return SurfaceDistanceEvaluator::create(mesh); });
  }
  // Taken from the future by the first stage that measures against the scan.
  std::optional<SurfaceDistanceEvaluator> to_scan;
  const auto scan_evaluator = [&]() -> StatusOr<const SurfaceDistanceEvaluator*> {
    if (!to_scan) {
      SCANRIG_ASSIGN_OR_RETURN(to_scan, to_scan_later.get());
    }
    return &*to_scan;
  };

  // ---- register (section 3) ----------------------------------------------------------------
  control.report("register", 0);
  RegisterScan register_scan;
  if (scan.is_mesh()) {
    register_scan.mesh = &scan.mesh;
  } else {
    register_scan.points = &scan.cloud;
  }
  SCANRIG_ASSIGN_OR_RETURN(
      RegisterResult registered,
      register_to_landmarks(tmpl, landmarks, register_scan, settings.registration, control));
  report["stages"]["register"] = to_json(registered.report);
  report["pose"] = to_json(registered.pose, tmpl.skeleton);
  SCANRIG_RETURN_IF_ERROR(out.write_mesh_artifact("registered.obj", registered.mesh));
  summary += absl::StrCat("register  joint RMS ", registered.report.joint_rms_mm, " mm, max ",
                          registered.report.joint_max_mm, " mm, ", registered.report.iterations,
                          " iterations (", registered.report.termination, ")\n");
  SCANRIG_RETURN_IF_ERROR(save_report());
  control.report("register", 1);
  if (stops_after(request, "register")) return finish();
  if (control.cancelled()) return cancelled();

  // ---- fit (section 4) ---------------------------------------------------------------------
  control.report("fit", 0);
  const PointCloud scan_points = scan.is_mesh() ? scan_from_mesh(scan.mesh) : scan.cloud;
  SCANRIG_ASSIGN_OR_RETURN(FitResult fitted, fit(registered.mesh, scan_points,
                                                 fit_settings_for(tmpl, settings.fit), control));
  report["stages"]["fit"] = to_json(fitted.report);
  // The fit's own report measures against its input (the registered mesh); against the template
  // it says what registration and fit together did to the mesh and its UV chart.
  report["stages"]["fit"]["quality_against_template"] =
      to_json(measure_mesh_quality(fitted.mesh, tmpl.mesh));
  SCANRIG_RETURN_IF_ERROR(out.write_mesh_artifact("fitted.obj", fitted.mesh));
  judged_fit = &fitted.report;
  summary += absl::StrCat(
      "fit       ", fit_mode_name(fitted.report.mode), ": vertex-to-scan mean ",
      1e3 * fitted.report.initial_distances.mean_m, " -> ",
      1e3 * fitted.report.final_distances.mean_m, " mm, ", fitted.report.iterations,
      " iterations, ", fitted.report.output_quality.flipped_triangles, " flipped triangles",
      fitted.report.poor_fit ? " (POOR FIT: " + fitted.report.poor_fit_reason + ")" : "", "\n");
  SCANRIG_RETURN_IF_ERROR(save_report());
  control.report("fit", 1);
  if (fitted.report.termination == FitTermination::kCancelled || control.cancelled()) {
    return cancelled();
  }
  if (stops_after(request, "fit")) return finish();
  if (fitted.report.poor_fit && settings.verdict.stop_after_poor_fit) {
    SCANRIG_RETURN_IF_ERROR(finish().status());  // the report says what was measured
    return absl::FailedPreconditionError(
        absl::StrCat("poor fit: ", fitted.report.poor_fit_reason,
                     "; the job stopped after the fit (verdict.stop_after_poor_fit)"));
  }

  // The export stage's pictures of the levels are rendered while reconstruct has them.
  const bool exporting = request.last_stage.empty() || stops_after(request, "export");
  std::optional<ExportStage> export_stage;
  if (exporting) export_stage.emplace(settings.export_settings, tmpl, registered.pose, fitted.mesh);
  // ---- export: avatar.glb and the preview pictures ------------------------------------------
  auto run_export = [&](DisplacementImage* displacement, const std::vector<uint8_t>* covered,
                        const std::vector<uint8_t>* displacement_png,
                        const TriangleMesh* layer) -> Status {
    control.report("export", 0);
    if (layer != nullptr && !layer->faces.empty()) export_stage->set_residual_layer(*layer);
    SCANRIG_ASSIGN_OR_RETURN(
        const ExportReport exported,
        export_stage->finish(request.out_dir, displacement, covered, displacement_png));
    for (const std::string& name : exported.files) out.record(name);
    report["stages"]["export"] = to_json(exported);
    summary += absl::StrCat("export    ", absl::StrJoin(exported.files, ", "), " (",
                            absl::SixDigits(exported.seconds_total), " s)\n");
    control.report("export", 1);
    return absl::OkStatus();
  };

  // ---- map (section 5) ---------------------------------------------------------------------
  if (!scan.is_mesh()) {
    // The displacement image rasterises the scan's triangles (Fig. 9); points alone give the
    // fitted control mesh but no detail layer.
    report["stages"]["map"] = {{"skipped", true},
                               {"reason", "the scan is a point cloud; the map needs triangles"}};
    summary += "map       skipped: the scan is a point cloud (the map needs its triangles)\n";
    if (exporting) SCANRIG_RETURN_IF_ERROR(run_export(nullptr, nullptr, nullptr, nullptr));
    return finish();
  }
  control.report("map", 0);
  SCANRIG_ASSIGN_OR_RETURN(MapResult mapped,
                           map_scan(fitted.mesh, scan.mesh, settings.map, control));
  report["stages"]["map"] = to_json(mapped.report);
  judged_map = &mapped.report;
  summary += absl::StrCat("map       ", format_map_report(mapped.report), "\n");
  // The residual layer: what no normal volume holds is carried beside the map, not dropped.
  SCANRIG_ASSIGN_OR_RETURN(
      ResidualLayer residual,
      extract_residual_layer(scan.mesh, mapped.scan_coordinates, fitted.mesh, settings.residual));
  report["stages"]["residual"] = to_json(residual.report);

  // ---- garment: a control mesh over cloth that joins the legs, or an arm to the torso -------
  const GarmentEvidence evidence =
      measure_garment_evidence(tmpl.skeleton, registered.pose, residual, settings.garment);
  json arm_bridges = json::array();
  for (const GarmentEvidence::ArmBridge& b : evidence.arm_bridges) {
    arm_bridges.push_back({{"area_fraction", b.area_fraction},
                           {"patches", b.patches},
                           {"reach", b.reach},
                           {"indicated", b.indicated}});
  }
  json garment = {{"variant", "body"},
                  {"leg_bridge_area_fraction", evidence.leg_bridge_area_fraction},
                  {"leg_bridge_patches", evidence.leg_bridge_patches},
                  {"hem_leg_position", evidence.hem_leg_position},
                  {"arm_bridges", arm_bridges},
                  {"body_residual_area_fraction", residual.report.area_fraction},
                  {"evidence", evidence.reason}};
  // Each variant the evidence asks for is registered, fitted and mapped like the body; the
  // pick is measured, not assumed (pipeline/garment_choice.h).
  struct VariantPass {
    MannequinShape shape;
    Template tmpl;
    ControlPass pass;
    bool wrap = false;  ///< the scan's wrap (pipeline/wrap_control.h), not a mannequin shape
  };
  std::vector<VariantPass> variants;
  json tried = json::array();
  const Stopwatch variant_time;
  for (const MannequinShape& shape : garment_variant_shapes(evidence)) {
    const std::string kind = garment_kind(shape);
    control.report("map", 0.5, kind + " variant");
    TemplateCacheReport variant_cache;
    StatusOr<Template> variant = load_garment_variant(request.template_name, shape, &variant_cache);
    if (!variant.ok()) {
      tried.push_back({{"variant", kind}, {"reason", std::string(variant.status().message())}});
      continue;
    }
    std::vector<std::string> straightened;
    const LandmarkSet variant_landmarks =
        shape.robe_hem_height_m > 0 ? robe_landmarks(landmarks, variant->skeleton, evidence,
                                                     settings.garment, &straightened)
                                    : landmarks;
    SCANRIG_ASSIGN_OR_RETURN(
        ControlPass pass, register_fit_and_map(*variant, variant_landmarks, scan.mesh, scan_points,
                                               settings, control));
    if (control.cancelled()) return cancelled();
    tried.push_back({{"variant", kind},
                     {"template", variant->name},
                     // What `scanrig animate` rebuilds it from (load_garment_variant rounds them).
                     {"hem_rest_height_m", shape.robe_hem_height_m},
                     {"arm_web_reach", shape.arm_web_reach},
                     {"provenance", variant->provenance},
                     {"template_vertices", variant->mesh.vertex_count()},
                     {"template_cache", to_json(variant_cache)},
                     {"straightened_knees", straightened},
                     {"residual_area_fraction", pass.residual.report.area_fraction},
                     {"fit_mean_m", pass.fitted.report.final_distances.mean_m},
                     {"fit_rms_m", pass.fitted.report.final_distances.rms_m}});
    variants.push_back({shape, *std::move(variant), std::move(pass)});
  }
  // The wrap is compared apart, by the error it leaves (below).
  std::optional<VariantPass> wrap_pass;
  if (settings.garment.try_wrap && settings.garment.enabled && evidence.any_indicated() &&
      evaluate_levels) {
    control.report("map", 0.5, "wrap");
    TriangleMesh skinned_body = tmpl.mesh;
    skinned_body.positions = fitted.mesh.positions;
    StatusOr<WrapControl> wrap =
        wrap_control(tmpl, registered.pose, skinned_body, scan.mesh, settings.garment);
    if (!wrap.ok()) {
      tried.push_back({{"variant", "wrap"}, {"reason", std::string(wrap.status().message())}});
    } else {
      ControlPass pass;
      pass.registered = registered;
      pass.registered.mesh = wrap->posed;
      SCANRIG_RETURN_IF_ERROR(
          fit_and_map(wrap->tmpl, scan.mesh, scan_points, settings, control, pass));
      if (control.cancelled()) return cancelled();
      tried.push_back({{"variant", "wrap"},
                       {"template", wrap->tmpl.name},
                       {"provenance", wrap->tmpl.provenance},
                       {"template_vertices", wrap->tmpl.mesh.vertex_count()},
                       {"wrap_seconds", wrap->wrap_seconds},
                       {"rig_seconds", wrap->rig_seconds},
                       {"unpose_residual_m", wrap->unpose_residual_m},
                       {"fit_rms_m", pass.fitted.report.final_distances.rms_m},
                       {"fit_mean_m", pass.fitted.report.final_distances.mean_m},
                       {"residual_area_fraction", pass.residual.report.area_fraction}});
      wrap_pass.emplace(
          VariantPass{MannequinShape{}, std::move(wrap->tmpl), std::move(pass), true});
    }
  }
  if (!tried.empty()) {
    std::vector<ControlMeasures> measures;
    for (const VariantPass& v : variants) {
      measures.push_back(
          {v.pass.residual.report.area_fraction, v.pass.fitted.report.final_distances.rms_m});
    }
    const GarmentPick pick =
        pick_garment_variant({residual.report.area_fraction, fitted.report.final_distances.rms_m},
                             measures, settings.garment);
    std::vector<std::string> reasons;
    for (size_t i = 0, c = 0; i < tried.size(); ++i) {
      if (tried[i]["variant"] == "wrap") continue;
      if (!tried[i].contains("template")) {
        reasons.push_back(absl::StrCat(tried[i]["variant"].get<std::string>(), ": ",
                                       tried[i]["reason"].get<std::string>()));
        continue;
      }
      tried[i]["reason"] = pick.choices[c].reason;
      tried[i]["kept_against_body"] = pick.choices[c].use_variant;
      reasons.push_back(
          absl::StrCat(tried[i]["variant"].get<std::string>(), ": ", pick.choices[c].reason));
      ++c;
    }
    std::string choice =
        pick.variant < 0 ? "kept the body"
                         : absl::StrCat("chose the ", garment_kind(variants[pick.variant].shape),
                                        " (of those kept, the closest fit)");
    // The wrap against that choice, by what the avatar would carry: level 2 with its residual
    // layer, measured both ways against the scan. Its fit cannot be compared with a limb
    // model's (it starts on the scan), and its residual layer can be larger (legs seen under
    // an open robe are no part of a closing) while its surface lies far closer to the scan.
    bool use_wrap = false;
    if (wrap_pass) {
      SCANRIG_ASSIGN_OR_RETURN(const SurfaceDistanceEvaluator* evaluator, scan_evaluator());
      const auto two_way_mean = [&](const FitResult& f, const MapResult& m,
                                    const ResidualLayer& r) -> StatusOr<double> {
        SCANRIG_ASSIGN_OR_RETURN(ReconstructedMesh rec, reconstruct_level(f.mesh, m.image, 2));
        const TriangleMesh mesh = r.mesh.faces.empty() ? rec.mesh : with_layer(rec.mesh, r.mesh);
        SCANRIG_ASSIGN_OR_RETURN(const MetricReport e,
                                 evaluator->evaluate(mesh, settings.metrics, control));
        return e.forward.mean_m + e.backward.mean_m;
      };
      const ControlPass& w = wrap_pass->pass;
      SCANRIG_ASSIGN_OR_RETURN(const double wrap_error,
                               two_way_mean(w.fitted, w.mapped, w.residual));
      const ControlPass* other = pick.variant < 0 ? nullptr : &variants[pick.variant].pass;
      SCANRIG_ASSIGN_OR_RETURN(const double other_error,
                               other ? two_way_mean(other->fitted, other->mapped, other->residual)
                                     : two_way_mean(fitted, mapped, residual));
      use_wrap = wrap_error < other_error;
      const std::string other_name =
          pick.variant < 0 ? "body" : garment_kind(variants[pick.variant].shape);
      const std::string why = absl::StrCat(
          "level 2 with its residual layer, mean error both ways summed: ", 1e3 * wrap_error,
          " mm against ", 1e3 * other_error, " mm with the ", other_name);
      for (json& t : tried) {
        if (t["variant"] == "wrap" && t.contains("template")) {
          t["reason"] = why;
          t["two_way_l2_mean_m"] = wrap_error;
          t["chosen"] = use_wrap;
        }
      }
      if (use_wrap) choice = "chose the wrap (" + why + ")";
      reasons.push_back("wrap: " + why);
    }
    garment["tried"] = tried;
    garment["body_fit_rms_m"] = fitted.report.final_distances.rms_m;
    garment["seconds"] = variant_time.seconds();
    garment["reason"] = absl::StrCat(choice, "; ", absl::StrJoin(reasons, "; "));
    if (use_wrap || pick.variant >= 0) {
      VariantPass& chosen = use_wrap ? *wrap_pass : variants[pick.variant];
      garment["variant"] = garment_kind(chosen.shape, chosen.wrap);
      garment["variant_template"] = chosen.tmpl.name;
      garment["hem_rest_height_m"] = chosen.shape.robe_hem_height_m;
      garment["arm_web_reach"] = chosen.shape.arm_web_reach;
      if (chosen.wrap) {
        // `scanrig animate` reads it back (animate/animate_result.h): it cannot be rebuilt.
        out.record(chosen.tmpl.name + ".glb");
        out.record(chosen.tmpl.name + ".template.json");
        SCANRIG_RETURN_IF_ERROR(write_template(chosen.tmpl, out.path("").string()));
      }
      tmpl = std::move(chosen.tmpl);
      ControlPass& pass = chosen.pass;
      registered = std::move(pass.registered);
      fitted = std::move(pass.fitted);
      mapped = std::move(pass.mapped);
      residual = std::move(pass.residual);
      report["pose"] = to_json(registered.pose, tmpl.skeleton);
      report["stages"]["register"] = to_json(registered.report);
      report["stages"]["fit"] = to_json(fitted.report);
      report["stages"]["fit"]["quality_against_template"] =
          to_json(measure_mesh_quality(fitted.mesh, tmpl.mesh));
      report["stages"]["map"] = to_json(mapped.report);
      report["stages"]["residual"] = to_json(residual.report);
      SCANRIG_RETURN_IF_ERROR(out.write_mesh_artifact("registered.obj", registered.mesh));
      SCANRIG_RETURN_IF_ERROR(out.write_mesh_artifact("fitted.obj", fitted.mesh));
      if (exporting) {
        export_stage.emplace(settings.export_settings, tmpl, registered.pose, fitted.mesh);
      }
      summary +=
          absl::StrCat("garment   ", tmpl.name, " (", tmpl.mesh.vertex_count(), " vertices; ",
                       tmpl.provenance, "): fit mean ", 1e3 * fitted.report.final_distances.mean_m,
                       " mm; map ", format_map_report(mapped.report), "\n");
    }
  }
  report["garment"] = garment;
  summary += absl::StrCat(
      "garment   ", garment["variant"].get<std::string>(), ": ", evidence.reason,
      garment.contains("reason") ? "; " + garment["reason"].get<std::string>() : std::string(),
      "\n");
  if (control.cancelled()) return cancelled();

  // Compressed while the levels are reconstructed and measured (from a copy the task owns).
  // The PNG is encoded once: its bytes are written and handed to the export, which embeds them.
  out.record("displacement.png");
  out.record("displacement.exr");
  auto png_promise = std::make_shared<std::promise<StatusOr<std::vector<uint8_t>>>>();
  const std::shared_future<StatusOr<std::vector<uint8_t>>> displacement_png =
      png_promise->get_future().share();
  writes.add([image = std::make_shared<const DisplacementImage>(mapped.image),
              png = out.path("displacement.png").string(),
              exr = out.path("displacement.exr").string(), png_promise]() -> Status {
    StatusOr<std::vector<uint8_t>> bytes = encode_displacement_png(*image);
    const Status written =
        bytes.ok() ? write_file_atomically(png, bytes->data(), bytes->size()) : bytes.status();
    png_promise->set_value(std::move(bytes));
    SCANRIG_RETURN_IF_ERROR(written);
    return write_displacement_image(exr, *image);
  });
  if (!residual.mesh.faces.empty()) {
    SCANRIG_RETURN_IF_ERROR(out.write_mesh_artifact("residual.ply", residual.mesh));
    summary += absl::StrCat("residual  ", residual.report.triangles, " triangles in ",
                            residual.report.components, " patches (",
                            absl::SixDigits(100 * residual.report.area_fraction),
                            " % of the scan's area) carried beside the map in every level\n");
    const json& largest = report["stages"]["residual"]["patches"][0];
    if (!largest["bridges"].get<std::string>().empty()) {
      summary += absl::StrCat("          the largest patch (",
                              absl::SixDigits(100 * largest["area_fraction"].get<double>()),
                              " % of the area) spans ", largest["bridges"].get<std::string>(),
                              ": a garment the control mesh does not cover\n");
    }
  }
  SCANRIG_RETURN_IF_ERROR(save_report());
  control.report("map", 1);
  if (stops_after(request, "map")) return finish();
  if (control.cancelled()) return cancelled();

  // ---- reconstruct and evaluate (sections 5 end, 6.1) --------------------------------------
  std::vector<LevelRow> rows;
  json levels = json::array();
  // The adaptive mesh's serial refinement runs beside the uniform levels' evaluation.
  std::future<StatusOr<ReconstructedMesh>> adaptive_later;
  AdaptiveReport adaptive_report;
  if (settings.adaptive_enabled) {
    adaptive_later = std::async(std::launch::async, [&] {
      return reconstruct_adaptive(fitted.mesh, mapped.image, settings.adaptive, &adaptive_report);
    });
  }
  // The scan's acceleration structure, area table and labels, built once for every level.
  if (evaluate_levels) {
    SCANRIG_RETURN_IF_ERROR(scan_evaluator().status());
  }
  auto evaluate_level = [&](const std::string& name, TriangleMesh& level_mesh,
                            bool heat_map) -> Status {
    LevelRow row{name, level_mesh.vertex_count(), level_mesh.face_count(), {}};
    // The avatar's surface at this level: the reconstruction and the residual layer.
    TriangleMesh combined;
    if (!residual.mesh.faces.empty()) combined = with_layer(level_mesh, residual.mesh);
    TriangleMesh& mesh = residual.mesh.faces.empty() ? level_mesh : combined;
    if (evaluate_levels) {
      control.report("evaluate", static_cast<double>(rows.size()) / (settings.max_level + 2), name);
      MetricSettings metric_settings = settings.metrics;
      metric_settings.per_vertex_error = heat_map;
      SCANRIG_ASSIGN_OR_RETURN(row.metrics, to_scan->evaluate(mesh, metric_settings, control));
      if (heat_map) {
        // The red end at the 98th percentile: a few mm at the fingers or a fold would otherwise
        // leave the whole body the blue of "below a tenth of the worst".
        const double red_m = percentile(row.metrics.vertex_error_m, 0.98);
        SCANRIG_RETURN_IF_ERROR(color_by_error(mesh, row.metrics.vertex_error_m, red_m));
        if (export_stage) {
          SCANRIG_RETURN_IF_ERROR(export_stage->set_heat_map_picture(name, mesh, red_m));
        }
        out.write_mesh_later(writes, "heatmap_" + name + ".ply", std::move(mesh));
      }
    }
    levels.push_back(level_json(row, mapped.report.unmapped_area_fraction));
    levels.back()["residual_triangles"] = residual.report.triangles;
    levels.back()["residual_area_fraction"] = residual.report.area_fraction;
    rows.push_back(std::move(row));
    return absl::OkStatus();
  };
  for (int level = 0; level <= settings.max_level; ++level) {
    control.report("reconstruct", static_cast<double>(level) / (settings.max_level + 1));
    SCANRIG_ASSIGN_OR_RETURN(ReconstructedMesh rec,
                             reconstruct_level(fitted.mesh, mapped.image, level));
    const std::string name = absl::StrCat("L", level);
    const std::string file = "level" + std::to_string(level) + ".ply";
    if (export_stage) SCANRIG_RETURN_IF_ERROR(export_stage->add_level_picture(rec.mesh));
    // The heat map is of the level the paper's figures show (L3), or the finest if lower; it
    // colours the mesh, so that level's file is written from a copy first.
    const bool heat_map = level == std::min(3, settings.max_level);
    if (heat_map) out.write_mesh_later(writes, file, rec.mesh);
    SCANRIG_RETURN_IF_ERROR(evaluate_level(name, rec.mesh, heat_map));
    if (!heat_map) out.write_mesh_later(writes, file, std::move(rec.mesh));
    if (control.cancelled()) return cancelled();
  }
  // The vector map beside the scalar one, on request: its levels are evaluated like the scalar
  // map's (with the residual layer) and reported apart; the scalar map stays the avatar's.
  std::vector<LevelRow> vector_rows;
  if (settings.vector_displacement.enabled && evaluate_levels) {
    control.report("evaluate", 1, "vector displacement");
    // The evaluator's index of the scan: built once, for the levels and for the bake.
    const ClosestPointIndex& scan_index = to_scan->index();
    const ClosestScanPoint closest = [&](Vec3 q, double max_m, Vec3* point) {
      const SurfaceHit hit = scan_index.closest(q, max_m);
      if (hit.found()) *point = hit.point;
      return hit.found();
    };
    VectorDisplacementReport bake_report;
    SCANRIG_ASSIGN_OR_RETURN(auto vector_map,
                             bake_vector_displacement(fitted.mesh, mapped.image, closest,
                                                      settings.vector_displacement, &bake_report));
    json vector_levels = json::array();
    for (int level = 0; level <= settings.max_level; ++level) {
      SCANRIG_ASSIGN_OR_RETURN(ReconstructedMesh rec,
                               reconstruct_level_vector(fitted.mesh, vector_map, level));
      LevelRow row{absl::StrCat("L", level), rec.mesh.vertex_count(), rec.mesh.face_count(), {}};
      const TriangleMesh mesh =
          residual.mesh.faces.empty() ? std::move(rec.mesh) : with_layer(rec.mesh, residual.mesh);
      SCANRIG_ASSIGN_OR_RETURN(row.metrics, to_scan->evaluate(mesh, settings.metrics, control));
      vector_levels.push_back(level_json(row, mapped.report.unmapped_area_fraction));
      vector_rows.push_back(std::move(row));
      if (control.cancelled()) return cancelled();
    }
    report["vector_displacement"] = {{"bake", to_json(bake_report)}, {"levels", vector_levels}};
    out.record("displacement_vector.exr");
    writes.add([map = std::make_shared<const VectorDisplacementImage>(std::move(vector_map)),
                path = out.path("displacement_vector.exr").string()]() {
      return write_vector_displacement_image(path, *map);
    });
    summary += absl::StrCat(
        "vector    ", bake_report.snapped_texels, " of ", bake_report.chart_texels,
        " texels moved beside the normal onto the scan (mean ",
        absl::SixDigits(1e3 * bake_report.mean_move_m), " mm), ", bake_report.unreached_texels,
        " with no scan within ", absl::SixDigits(1e3 * settings.vector_displacement.max_move_m),
        " mm; displacement_vector.exr, its levels evaluated, not exported\n");
  }
  if (settings.adaptive_enabled) {
    SCANRIG_ASSIGN_OR_RETURN(ReconstructedMesh rec, adaptive_later.get());
    report["stages"]["reconstruct"] = {{"adaptive", to_json(adaptive_report)}};
    SCANRIG_RETURN_IF_ERROR(evaluate_level("adaptive", rec.mesh, false));
    out.write_mesh_later(writes, "adaptive.ply", std::move(rec.mesh));
  }
  report["levels"] = levels;
  if (to_scan) {
    report["stages"]["evaluate"] = {{"scan_structure_seconds", to_scan->build_seconds()}};
  }
  if (evaluate_levels) {
    // The judged level: the verdict's, or the finest uniform level evaluated.
    judged_level_index = std::min(settings.verdict.level, settings.max_level);
    judged_level = &rows[judged_level_index].metrics;
  }
  report["quantisation_error_m"] = mapped.report.quantisation_error_m;
  if (evaluate_levels) {
    summary += absl::StrCat("evaluate  reconstruction",
                            residual.mesh.faces.empty() ? "" : " (with the residual layer)",
                            " -> scan (mean, RMS, max) and scan -> reconstruction:\n");
    summary += format_table(rows, mapped.report.quantisation_error_m);
    if (!vector_rows.empty()) {
      summary += "evaluate  the vector map's levels, the same way:\n";
      summary += format_table(vector_rows, mapped.report.quantisation_error_m);
    }
  } else {
    summary += absl::StrCat("reconstruct levels 0-", settings.max_level,
                            settings.adaptive_enabled ? " and adaptive" : "", " written\n");
  }
  control.report("evaluate", 1);
  if (exporting) {
    SCANRIG_RETURN_IF_ERROR(save_report());
    if (control.cancelled()) return cancelled();
    const StatusOr<std::vector<uint8_t>>& png = displacement_png.get();
    SCANRIG_RETURN_IF_ERROR(png.status());
    SCANRIG_RETURN_IF_ERROR(run_export(&mapped.image, &mapped.covered, &*png, &residual.mesh));
  }
  spdlog::info("pipeline finished in {:.2f} s", total.seconds());
  return finish();
}

}  // namespace scanrig
