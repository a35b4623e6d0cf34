#pragma once
// The pipeline's last stage, "export" (docs/pipeline.md): what a web portal or game engine loads
// and what a person looks at first, beside report.json:
//   avatar.glb                the fitted control mesh in the skeleton's rest pose, skinned, with
//                             the pelt UVs and the displacement image (animate/export_glb.h,
//                             extension SCANRIG_displacement)
//   normal_map.png            the displacement baked into a tangent-space normal map over the
//                             pelt UVs (animate/normal_map.h), embedded in every glb as its
//                             standard normalTexture, so clients ignoring the extension show
//                             the detail
//   avatar_L1.glb ...         levels 1..draco_max_level, each a file of its own (a client picks
//                             one, never draws two), same rig, UVs, material and normal map;
//   avatar_L1.draco.glb ...   the same Draco-compressed (KHR_draco_mesh_compression, required)
//   preview_fitted.png        the fitted control mesh in the scan's pose (flat shaded)
//   preview_levels.png        levels 0..max_level side by side, same camera (Tables 1-2)
//   preview_heatmap_L3.png    the reconstruction error of the evaluated level as colours (Fig. 11)
//   preview_displacement.png  the displacement map itself (Fig. 10), 0 = mid grey, texels no
//                             scan triangle wrote (off the chart, holes) in a pale background
//
// Level and heat-map pictures are rendered while the pipeline still has those meshes (so the
// 700k-triangle finest level is not kept until the end); finish() writes everything.
//
//   ExportStage stage(settings.export_settings, tmpl, registered.pose, fitted.mesh);
//   for each level: SCANRIG_RETURN_IF_ERROR(stage.add_level_picture(level_mesh));
//   SCANRIG_RETURN_IF_ERROR(stage.set_heat_map_picture("L3", coloured_level3, max_error_m));
//   SCANRIG_ASSIGN_OR_RETURN(ExportReport r,
//                            stage.finish(out_dir, &mapped.image, &covered, &png_bytes));
#include <cstdint>
#include <string>
#include <vector>

#include "core/status.h"
#include "map/displacement_image.h"
#include "mesh/triangle_mesh.h"
#include "model/skeleton.h"
#include "render/render.h"

namespace scanrig {

struct Template;

struct ExportSettings {
  /// Write avatar.glb (the rigged control mesh with the displacement image).
  bool glb = true;
  /// Write the preview PNGs. Each costs a software render: ~0.05 s for the 700k-triangle level 4.
  bool pictures = true;
  /// Height of each rendered view in pixels; a view is 3/4 as wide (a standing subject). Larger
  /// pictures cost render and PNG time in proportion to the pixels.
  int picture_height = 384;
  /// Levels 1..this, each reconstructed in the rest pose, skinned (weights blended from the
  /// control triangle) and written as avatar_L<n>.glb (and avatar_L<n>.draco.glb with
  /// level_draco); 0 writes no level files. Level 3 is ~170k triangles (~6 MB plain, ~1 MB
  /// Draco); level 4 would quadruple time and size.
  int draco_max_level = 3;
  /// Also write each level Draco-compressed, beside the plain file.
  bool level_draco = true;
  /// The baked normal map's side in texels (animate/normal_map.h); 0: no normal map.
  int normal_map_size = 1024;
  /// The displacement picture's larger side in pixels: the map is box-filtered down to at most
  /// this (a 2048^2 map as a 512^2 picture), never up.
  int displacement_picture_size = 512;
  /// Every glb with a root bone on the floor under the hips (animate/export_glb.h), the joint
  /// engines take root motion from.
  bool root_bone = false;
  /// Every glb bound in a T-pose (animate/t_pose.h) instead of the template's A-pose: the
  /// control mesh, the levels and the joints in that pose, for engines that expect one.
  bool t_pose = false;
  /// Every glb carries a looping walk cycle as its glTF animation "walk" (animate/gait_cycle.h,
  /// made from the skeleton's DOFs, in place), so a viewer or engine has a clip to play.
  bool walk_clip = true;

  Status validate() const;
};

struct ExportReport {
  std::vector<std::string> files;  ///< written, relative to the output folder, in order
  int64_t glb_bytes = 0;
  bool glb_has_displacement = false;  ///< false for a point-cloud scan (no map)
  /// Triangles of the residual layer carried in avatar.glb and the level files as one more
  /// skinned primitive (0: none, or left out with export.t_pose).
  int64_t glb_residual_triangles = 0;
  /// Keys of the walk clip in every glb (export.walk_clip; 0: none).
  int glb_walk_frames = 0;
  /// Largest distance between the fitted mesh and its unposed rest mesh re-posed by the fitted
  /// pose (the inverse-skinning round trip), m.
  double unpose_residual_m = 0;
  int view_width = 0, view_height = 0;      ///< pixels of one rendered view
  int level_pictures = 0;                   ///< views in preview_levels.png
  std::string heat_map_level;               ///< "L3" (or the finest level when fewer); empty: none
  double heat_map_max_error_m = 0;          ///< the red end of the heat map's colour ramp
  double displacement_picture_range_m = 0;  ///< the picture spans d in [-range, +range]
  int64_t triangles_rendered = 0;
  int64_t pixels_covered_fitted = 0;  ///< silhouette of preview_fitted.png, pixels
  double seconds_unpose = 0;
  int64_t levels_glb_bytes = 0;         ///< every level file together; 0 if none written
  int64_t levels_glb_triangles = 0;     ///< of the levels together (each counted once)
  double normal_map_mean_tilt_rad = 0;  ///< NormalMapReport::mean_tilt_rad; 0 without a map
  double seconds_glb = 0;
  double seconds_levels_glb = 0;  ///< reconstructing, skinning, writing and encoding the levels
  double seconds_render = 0;      ///< every view, including those rendered during reconstruct
  double seconds_png = 0;         ///< PNG encoding and writing
  double seconds_total = 0;       ///< the stage's cost to a run: render + finish()
};

class ExportStage {
 public:
  /// The views look at `fitted` (posed by `pose`) from the subject's front-left, slightly from
  /// above, in the subject's own frame (the root's orientation), so a scan captured facing any
  /// direction is pictured alike. References are kept: they must outlive the stage.
  ExportStage(const ExportSettings& settings, const Template& tmpl, const Pose& pose,
              const TriangleMesh& fitted);

  /// Renders one reconstruction level for preview_levels.png (call in level order).
  Status add_level_picture(const TriangleMesh& level);
  /// Renders a level coloured by its error (metrics/surface_distance.h color_by_error).
  Status set_heat_map_picture(const std::string& level_name, const TriangleMesh& coloured,
                              double max_error_m);
  /// The residual layer (map/residual_layer.h, posed like `fitted`, skinned): unposed with the
  /// control and carried in avatar.glb and the level files. Kept by reference. Not with
  /// export.t_pose: the layer is not re-posed into the T-pose (the report says 0 triangles).
  void set_residual_layer(const TriangleMesh& layer) { residual_layer_ = &layer; }

  /// Writes avatar.glb and the pictures into `out_dir`. `displacement` (null for a point-cloud
  /// scan) is moved from; `covered` (map_scan's, may be null) marks the texels a scan triangle
  /// wrote. `displacement_png`, if given, is encode_displacement_png of that image (the bytes
  /// of the map stage's displacement.png, handed over in memory), embedded in avatar.glb as is
  /// rather than encoded again. The level files are written on a second thread meanwhile.
  /// Errors: what unposing or the glb writer report, files that
  /// cannot be written.
  StatusOr<ExportReport> finish(const std::string& out_dir, DisplacementImage* displacement,
                                const std::vector<uint8_t>* covered,
                                const std::vector<uint8_t>* displacement_png = nullptr);

 private:
  StatusOr<Image> render_view(const TriangleMesh& mesh, RenderSettings::Shading shading,
                              double ambient, RenderReport* render_report = nullptr);

  const ExportSettings& settings_;
  const Template& tmpl_;
  const Pose& pose_;
  const TriangleMesh& fitted_;
  const TriangleMesh* residual_layer_ = nullptr;
  Camera camera_;
  std::vector<Image> levels_;
  Image heat_map_;
  ExportReport report_;
};

/// The displacement map as a picture (Fig. 10): box-filtered to at most `max_size` pixels a
/// side, grey from -range (black) to +range (white) with range the larger magnitude of the 1st
/// and 99th percentile, so d = 0 is mid grey; texels not `covered` (if given) are `background`.
StatusOr<Image> displacement_picture(const DisplacementImage& image,
                                     const std::vector<uint8_t>* covered, int max_size,
                                     double* range_m = nullptr,
                                     Rgba8 background = {228, 232, 240, 255});

}  // namespace scanrig
