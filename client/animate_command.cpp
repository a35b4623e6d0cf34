// scanrig animate RESULT_DIR --bvh FILE [--level L] --out DIR: drives a pipeline result with a
// BVH motion-capture clip (paper 6.2) and writes the reconstructed detail surface per frame
// (frame_NNNN.ply), a few rendered frames (frame_NNNN.png) and the rigged animated.glb.
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "animate/animate_result.h"
#include "animate/bvh.h"
#include "client/command.h"

namespace scanrig::cli {
namespace {

struct AnimateOptions {
  std::string result_dir;
  std::string bvh;
  std::string out;
  std::string makehuman_dir;
  std::string rig;
  int level = 2;
  int first_frame = 0;
  int frames = -1;
  int step = 1;
  int pictures = 4;
  bool no_meshes = false;
  bool in_place = false;
  bool loop = false;
  double loop_blend_s = 0.5;
  bool root_bone = false;
  bool t_pose = false;
};

int fail(const Status& s) {
  std::fprintf(stderr, "scanrig animate: %s\n", std::string(s.message()).c_str());
  return kExitFailed;
}

int run_animate(const AnimateOptions& o) {
  StatusOr<BvhClip> clip = read_bvh(o.bvh);
  if (!clip.ok()) return fail(clip.status());
  StatusOr<AnimatableResult> result = load_animatable_result(o.result_dir, o.makehuman_dir);
  if (!result.ok()) return fail(result.status());
  AnimateFilesSettings settings;
  settings.level = o.level;
  settings.pictures = o.pictures;
  settings.write_frame_meshes = !o.no_meshes;
  settings.retarget.rig = o.rig;
  settings.retarget.first_frame = o.first_frame;
  settings.retarget.frame_count = o.frames;
  settings.retarget.frame_step = o.step;
  settings.retarget.in_place = o.in_place;
  settings.loop = o.loop;
  settings.loop_settings.blend_s = o.loop_blend_s;
  settings.root_bone = o.root_bone;
  settings.t_pose = o.t_pose;
  StatusOr<AnimateFilesReport> report = animate_to_files(*result, *clip, o.out, settings);
  if (!report.ok()) return fail(report.status());
  std::printf(
      "animate: template %s, rig %s, %d frames at %.1f Hz, level %d (%lld vertices), "
      "leg scale %.4g m/unit, %zu files in %s (%.1f s)\n",
      result->template_name.c_str(), report->retarget.rig.c_str(), report->frames,
      1.0 / report->retarget.frame_time_s, o.level, static_cast<long long>(report->detail_vertices),
      report->retarget.leg_scale, report->files.size(), o.out.c_str(), report->seconds);
  if (o.loop) {
    const LoopReport& l = report->loop;
    std::printf(
        "loop: %d of %d frames, %d blended; the seam's largest joint step %.1f -> %.1f deg "
        "(the clip's largest %.1f deg)\n",
        l.frames, l.frames_before, l.blend_frames, l.seam_step_before_rad * 180 / M_PI,
        l.seam_step_after_rad * 180 / M_PI, l.max_step_rad * 180 / M_PI);
  }
  return kExitOk;
}

}  // namespace

void add_animate_command(CLI::App& app, CommandResult& result) {
  auto opts = std::make_shared<AnimateOptions>();
  CLI::App* cmd = app.add_subcommand(
      "animate", "Drive a result with a BVH clip: detail mesh per frame, pictures, rigged .glb");
  cmd->add_option("result_dir", opts->result_dir, "output folder of `scanrig run`")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--bvh", opts->bvh, "motion capture clip (.bvh)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", opts->out, "folder for the frames and animated.glb")->required();
  cmd->add_option("--level", opts->level, "reconstruction level of the frame meshes (0-6)")
      ->capture_default_str()
      ->check(CLI::Range(0, 6));
  cmd->add_option("--rig", opts->rig,
                  "BVH rig map: hanim, cmu, cmu-daz, makehuman-1.0, makehuman-default "
                  "(default: detected from the joint names)");
  cmd->add_option("--first-frame", opts->first_frame, "first clip frame")->capture_default_str();
  cmd->add_option("--frames", opts->frames, "number of output frames (-1: to the end)")
      ->capture_default_str();
  cmd->add_option("--step", opts->step, "use every n-th clip frame")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--pictures", opts->pictures, "rendered frames (PNG)")->capture_default_str();
  cmd->add_flag("--no-meshes", opts->no_meshes, "skip the per-frame PLY meshes");
  cmd->add_flag("--in-place", opts->in_place, "keep the root's horizontal position fixed");
  cmd->add_flag("--loop", opts->loop,
                "end the clip where it is most like its first frame and blend the rest, so that "
                "it loops without a jump");
  cmd->add_option("--loop-blend-s", opts->loop_blend_s, "seconds blended before the loop's seam")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--root-bone", opts->root_bone,
                "animated.glb gets a root bone on the floor under the hips carrying the root "
                "motion");
  cmd->add_flag("--t-pose", opts->t_pose,
                "animated.glb bound in a T-pose (arms along the sides' horizontal) for engines "
                "that expect one");
  cmd->add_option("--makehuman-dir", opts->makehuman_dir,
                  "MakeHuman files for results of the makehuman template");
  cmd->callback([opts, &result] { result.exit_code = run_animate(*opts); });
}

}  // namespace scanrig::cli
