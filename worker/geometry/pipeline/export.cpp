#include "pipeline/export.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <future>
#include <optional>

#include "absl/strings/str_cat.h"
#include "animate/animate_result.h"
#include "animate/export_glb.h"
#include "animate/gait_cycle.h"
#include "animate/normal_map.h"
#include "animate/t_pose.h"
#include "core/file_io.h"
#include "core/percentile.h"
#include "core/stopwatch.h"
#include "model/kinematics.h"
#include "model/template.h"
#include "reconstruct/reconstruct.h"

namespace scanrig {
namespace {

namespace fs = std::filesystem;

// An orthographic view of `mesh` in the subject's frame (root orientation R: the template faces
// +Z with Y up at rest), tight around the mesh's projection with a margin for the detail layer.
Camera subject_camera(const Skeleton& skeleton, const Pose& pose, const TriangleMesh& mesh,
                      double aspect) {
  const SkeletonState state = forward_kinematics(skeleton, pose);
  const Mat3& R = state.joint_world[kRoot].linear;
  const Vec3 up = normalized(R * Vec3{0, 1, 0});
  // From the front, a little from the subject's left (+X) and from above.
  const Vec3 forward = normalized(R * Vec3{-0.4, -0.2, -1.0});
  const Vec3 right = normalized(cross(forward, up));
  const Vec3 view_up = cross(right, forward);
  Bounds b;  // in (right, view_up, forward) coordinates
  for (const Vec3& p : mesh.positions) {
    const Vec3 q{dot(p, right), dot(p, view_up), dot(p, forward)};
    for (int k = 0; k < 3; ++k) {
      b.min[k] = std::min(b.min[k], q[k]);
      b.max[k] = std::max(b.max[k], q[k]);
    }
  }
  Camera camera;
  camera.kind = Camera::Kind::kOrthographic;
  if (b.empty()) return camera;
  const Vec3 c = b.center(), size = b.size();
  const Vec3 centre = c.x * right + c.y * view_up + c.z * forward;
  camera.ortho_height_m = 1.08 * std::max({size.y, size.x / aspect, 1e-3});
  const double back_off = 0.5 * size.z + 1.0;
  camera.target = centre;
  camera.eye = centre - back_off * forward;
  camera.up = up;
  camera.near_m = 1e-3;
  camera.far_m = 2.0 * back_off + size.z + 1.0;
  return camera;
}

}  // namespace

StatusOr<Image> displacement_picture(const DisplacementImage& image,
                                     const std::vector<uint8_t>* covered, int max_size,
                                     double* range_m, Rgba8 background) {
  if (image.empty() || image.d_m.size() != size_t(image.width) * image.height) {
    return absl::InvalidArgumentError("the displacement image is empty or its size is wrong");
  }
  if (covered && covered->size() != image.d_m.size()) {
    return absl::InvalidArgumentError("the coverage mask does not match the displacement image");
  }
  if (max_size < 1) return absl::InvalidArgumentError("max_size must be positive");
  const int factor = std::max(1, (std::max(image.width, image.height) + max_size - 1) / max_size);
  const int w = (image.width + factor - 1) / factor, h = (image.height + factor - 1) / factor;
  std::vector<double> values(size_t(w) * h, std::nan(""));
  std::vector<double> finite;
  finite.reserve(values.size());
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      double sum = 0;
      int n = 0;
      for (int yy = y * factor; yy < std::min(image.height, (y + 1) * factor); ++yy) {
        for (int xx = x * factor; xx < std::min(image.width, (x + 1) * factor); ++xx) {
          const size_t i = size_t(yy) * image.width + xx;
          if ((covered && !(*covered)[i]) || !std::isfinite(image.d_m[i])) continue;
          sum += image.d_m[i];
          ++n;
        }
      }
      if (n > 0) {
        values[size_t(y) * w + x] = sum / n;
        finite.push_back(sum / n);
      }
    }
  }
  // A robust symmetric range: a few extreme texels (folds, outliers) must not grey out the rest.
  const double range =
      std::max({std::abs(percentile(finite, 0.01)), std::abs(percentile(finite, 0.99)), 1e-6});
  if (range_m) *range_m = range;
  return grey_image(values, w, h, -range, range, background);
}

ExportStage::ExportStage(const ExportSettings& settings, const Template& tmpl, const Pose& pose,
                         const TriangleMesh& fitted)
    : settings_(settings), tmpl_(tmpl), pose_(pose), fitted_(fitted) {
  report_.view_height = settings_.picture_height;
  report_.view_width = settings_.picture_height * 3 / 4;
  camera_ = subject_camera(tmpl_.skeleton, pose_, fitted_,
                           static_cast<double>(report_.view_width) / report_.view_height);
}

StatusOr<Image> ExportStage::render_view(const TriangleMesh& mesh, RenderSettings::Shading shading,
                                         double ambient, RenderReport* render_report) {
  const Stopwatch watch;
  RenderSettings rs;
  rs.width = report_.view_width;
  rs.height = report_.view_height;
  rs.shading = shading;
  rs.ambient = ambient;
  RenderReport rr;
  SCANRIG_ASSIGN_OR_RETURN(Image image, render_mesh(mesh, camera_, rs, &rr));
  report_.triangles_rendered += rr.triangles_drawn;
  if (render_report) *render_report = rr;
  report_.seconds_render += watch.seconds();
  return image;
}

Status ExportStage::add_level_picture(const TriangleMesh& level) {
  if (!settings_.pictures) return absl::OkStatus();
  // Flat shading: the coarse levels show their facets as the paper's figures do, and the fine
  // ones are smooth at this size anyway (and have no vertex normals to interpolate).
  SCANRIG_ASSIGN_OR_RETURN(Image image, render_view(level, RenderSettings::Shading::kFlat, 0.25));
  levels_.push_back(std::move(image));
  return absl::OkStatus();
}

Status ExportStage::set_heat_map_picture(const std::string& level_name,
                                         const TriangleMesh& coloured, double max_error_m) {
  if (!settings_.pictures) return absl::OkStatus();
  // A high ambient term keeps the colours readable while the shading still shows the shape.
  SCANRIG_ASSIGN_OR_RETURN(heat_map_, render_view(coloured, RenderSettings::Shading::kFlat, 0.6));
  report_.heat_map_level = level_name;
  report_.heat_map_max_error_m = max_error_m;
  return absl::OkStatus();
}

StatusOr<ExportReport> ExportStage::finish(const std::string& out_dir,
                                           DisplacementImage* displacement,
                                           const std::vector<uint8_t>* covered,
                                           const std::vector<uint8_t>* displacement_png) {
  const Stopwatch watch;
  const double render_before = report_.seconds_render;
  const fs::path dir(out_dir);
  auto write_picture = [&](const std::string& name, const Image& image) -> Status {
    const Stopwatch png_watch;
    SCANRIG_RETURN_IF_ERROR(write_png(image, (dir / name).string()));
    report_.files.push_back(name);
    report_.seconds_png += png_watch.seconds();
    return absl::OkStatus();
  };
  // The map's picture first: the glb part below takes the image.
  Image map_picture;
  if (settings_.pictures && displacement) {
    const Stopwatch render_watch;
    SCANRIG_ASSIGN_OR_RETURN(
        map_picture,
        displacement_picture(*displacement, covered, settings_.displacement_picture_size,
                             &report_.displacement_picture_range_m));
    report_.seconds_render += render_watch.seconds();
  }

  // The level files are reconstructed, skinned and encoded on a thread of their own while this
  // one renders the pictures and writes avatar.glb: the stage is the run's serial tail.
  struct LevelFiles {
    std::vector<std::string> files;
    int64_t bytes = 0, triangles = 0;
    double seconds = 0;
  } level_files;
  std::vector<std::string> glb_files;  // normal_map.png, avatar.glb: after the pictures
  std::optional<AnimatableResult> rest;
  const TriangleMesh* control = nullptr;
  const Skeleton* skeleton = nullptr;
  TPoseRest t_pose;
  GlbExportSettings gs;
  std::optional<GlbAnimation> walk;
  BakedNormalMap baked;
  std::future<Status> levels_written;  // declared after what it reads: joined first
  Stopwatch laps;
  double normal_map_seconds = 0;
  if (settings_.glb) {
    SCANRIG_ASSIGN_OR_RETURN(
        rest, make_animatable_result(tmpl_, fitted_, pose_,
                                     displacement ? std::move(*displacement) : DisplacementImage{},
                                     residual_layer_));
    report_.unpose_residual_m = rest->unpose_residual_m;
    // The rest every file is bound in: the template's A-pose, or the T-pose.
    control = &rest->rest_control;
    skeleton = &rest->skeleton;
    if (settings_.t_pose) {
      SCANRIG_ASSIGN_OR_RETURN(t_pose, t_pose_rest(rest->rest_control, rest->skeleton));
      control = &t_pose.control;
      skeleton = &t_pose.skeleton;
    }
    report_.seconds_unpose = laps.lap();
    if (settings_.walk_clip) {
      // On the template's DOFs; with t_pose the export re-expresses it against that rest.
      SCANRIG_ASSIGN_OR_RETURN(GaitCycle cycle, gait_cycle(rest->skeleton));
      walk = GlbAnimation{"walk", cycle.frame_time_s, std::move(cycle.poses)};
      report_.glb_walk_frames = static_cast<int>(walk->poses.size());
    }
    gs.mesh_name = "avatar";
    gs.root_bone = settings_.root_bone;
    if (settings_.t_pose) gs.rest_rotations = &t_pose.rotation;
    if (!settings_.t_pose && !rest->rest_layer.faces.empty()) {
      gs.residual_layer = &rest->rest_layer;
      report_.glb_residual_triangles = rest->rest_layer.face_count();
    }
    if (displacement) gs.displacement_png = displacement_png;
    gs.normal_map = displacement && settings_.normal_map_size > 0;
    if (gs.normal_map) {
      gs.normal_map_settings.size = settings_.normal_map_size;
      SCANRIG_ASSIGN_OR_RETURN(
          baked, bake_control_normal_map(*control, rest->displacement, gs.normal_map_settings));
      SCANRIG_RETURN_IF_ERROR(write_file_atomically((dir / "normal_map.png").string(),
                                                    baked.png.data(), baked.png.size()));
      glb_files.push_back("normal_map.png");
      report_.normal_map_mean_tilt_rad = baked.report.mean_tilt_rad;
      gs.baked_normal_map = &baked;
    }
    normal_map_seconds = laps.lap();
    if (displacement && settings_.draco_max_level > 0) {
      levels_written = std::async(std::launch::async, [&, level_gs = gs]() mutable -> Status {
        const Stopwatch levels_watch;
        const DracoLevelSettings draco;
        for (int level = 1; level <= settings_.draco_max_level; ++level) {
          SCANRIG_ASSIGN_OR_RETURN(const ReconstructedMesh rec,
                                   reconstruct_level(*control, rest->displacement, level));
          level_files.triangles += rec.mesh.face_count();
          const std::string name = absl::StrCat("avatar_L", level);
          LevelGlbPaths paths;
          paths.plain = (dir / (name + ".glb")).string();
          if (settings_.level_draco) paths.draco = (dir / (name + ".draco.glb")).string();
          level_gs.mesh_name = name;
          SCANRIG_RETURN_IF_ERROR(export_level_glb(*control, *skeleton, rec, &rest->displacement,
                                                   paths, level_gs, draco,
                                                   walk ? &*walk : nullptr));
          for (const std::string& file : {paths.plain, paths.draco}) {
            if (file.empty()) continue;
            std::error_code ec;
            level_files.bytes += static_cast<int64_t>(fs::file_size(file, ec));
            level_files.files.push_back(fs::path(file).filename().string());
          }
        }
        level_files.seconds = levels_watch.seconds();
        return absl::OkStatus();
      });
    }
  }
  if (settings_.pictures) {
    RenderReport rr;
    SCANRIG_ASSIGN_OR_RETURN(const Image fitted,
                             render_view(fitted_, RenderSettings::Shading::kFlat, 0.25, &rr));
    report_.pixels_covered_fitted = rr.pixels_covered;
    SCANRIG_RETURN_IF_ERROR(write_picture("preview_fitted.png", fitted));
    if (!levels_.empty()) {
      report_.level_pictures = static_cast<int>(levels_.size());
      SCANRIG_RETURN_IF_ERROR(write_picture("preview_levels.png", concat_horizontal(levels_)));
    }
    if (!report_.heat_map_level.empty()) {
      SCANRIG_RETURN_IF_ERROR(
          write_picture("preview_heatmap_" + report_.heat_map_level + ".png", heat_map_));
    }
    if (displacement) {
      SCANRIG_RETURN_IF_ERROR(write_picture("preview_displacement.png", map_picture));
    }
  }
  if (settings_.glb) {
    laps.lap();
    const fs::path path = dir / "avatar.glb";
    SCANRIG_RETURN_IF_ERROR(export_rigged_glb(*control, *skeleton,
                                              displacement ? &rest->displacement : nullptr,
                                              walk ? &*walk : nullptr, path.string(), gs));
    std::error_code ec;
    report_.glb_bytes = static_cast<int64_t>(fs::file_size(path, ec));
    report_.glb_has_displacement = displacement != nullptr;
    glb_files.push_back("avatar.glb");
    report_.seconds_glb = normal_map_seconds + laps.lap();
    if (levels_written.valid()) {
      SCANRIG_RETURN_IF_ERROR(levels_written.get());
      glb_files.insert(glb_files.end(), level_files.files.begin(), level_files.files.end());
      report_.levels_glb_bytes = level_files.bytes;
      report_.levels_glb_triangles = level_files.triangles;
      report_.seconds_levels_glb = level_files.seconds;
    }
    report_.files.insert(report_.files.end(), glb_files.begin(), glb_files.end());
  }
  // Rendering during reconstruct counts too: it is what the stage adds to a run.
  report_.seconds_total = watch.seconds() + render_before;
  spdlog::info(
      "export: {} files in {:.3f} s (render {:.3f}, png {:.3f}, glb {:.3f}, Draco levels {:.3f})",
      report_.files.size(), report_.seconds_total, report_.seconds_render, report_.seconds_png,
      report_.seconds_glb, report_.seconds_levels_glb);
  return report_;
}

}  // namespace scanrig
