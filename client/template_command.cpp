// scanrig template info NAME [--makehuman-dir DIR]: vertex/face counts, UV chart quality and
// landmarks of a template; scanrig template export NAME --out DIR: writes DIR/NAME.glb and
// DIR/NAME.template.json (format: worker/geometry/model/TEMPLATE_FORMAT.md). NAME is
// "mannequin", "makehuman" (files from --makehuman-dir or $SCANRIG_MAKEHUMAN_DIR) or a path to
// a NAME.glb.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <string>

#include "client/command.h"
#include "core/stopwatch.h"
#include "model/template.h"

namespace scanrig::cli {
namespace {

struct TemplateOptions {
  std::string name;
  std::string makehuman_dir;
  std::string out;
};

int fail(const char* what, const Status& s) {
  std::fprintf(stderr, "scanrig template %s: %s\n", what, std::string(s.message()).c_str());
  return kExitFailed;
}

int run_info(const TemplateOptions& o) {
  const Stopwatch watch;
  StatusOr<Template> t = load_template(o.name, o.makehuman_dir);
  if (!t.ok()) return fail("info", t.status());
  const double seconds = watch.seconds();
  const UvChartStats uv = uv_chart_stats(t->mesh);
  int joints = 0, sites = 0, surface = 0;
  for (const LandmarkDefinition& d : t->landmarks) {
    joints += d.kind == LandmarkDefinition::Kind::kJoint;
    sites += d.kind == LandmarkDefinition::Kind::kSite;
    surface += d.kind == LandmarkDefinition::Kind::kSurface;
  }
  std::printf("template %s (loaded in %.2f s)\n", t->name.c_str(), seconds);
  std::printf("  mesh: %d vertices, %d faces, %zu UVs\n", t->mesh.vertex_count(),
              t->mesh.face_count(), t->mesh.uvs.size());
  std::printf(
      "  uv: %d chart(s), %d flipped triangles, %d boundary crossings, stretch mean %.3f max "
      "%.3f, %.1f %% of [0,1]^2 used\n",
      uv.chart_count, uv.flipped_triangles, uv.boundary_crossings, uv.mean_stretch, uv.max_stretch,
      100 * uv.uv_area_fraction);
  std::printf("  skeleton: %d joints, %d DOFs, %zu sites\n", static_cast<int>(kJointCount),
              t->skeleton.dof_count(), t->skeleton.sites.size());
  std::printf("  landmarks: %zu (%d joints, %d sites, %d surface points)\n", t->landmarks.size(),
              joints, sites, surface);
  if (!t->provenance.empty()) std::printf("  provenance: %s\n", t->provenance.c_str());
  return kExitOk;
}

int run_export(const TemplateOptions& o) {
  StatusOr<Template> t = load_template(o.name, o.makehuman_dir);
  if (!t.ok()) return fail("export", t.status());
  if (const Status s = write_template(*t, o.out); !s.ok()) return fail("export", s);
  std::printf("wrote %s/%s.glb and %s/%s.template.json\n", o.out.c_str(), t->name.c_str(),
              o.out.c_str(), t->name.c_str());
  return kExitOk;
}

}  // namespace

void add_template_command(CLI::App& app, CommandResult& result) {
  auto o = std::make_shared<TemplateOptions>();
  CLI::App* cmd = app.add_subcommand("template", "Inspect or export the generic templates");
  cmd->require_subcommand(1);
  const char* name_help = "mannequin, makehuman, or a path to NAME.glb";
  const char* mh_help = "folder with the MakeHuman files (default: $SCANRIG_MAKEHUMAN_DIR)";

  CLI::App* info = cmd->add_subcommand("info", "Counts, UV chart quality and landmarks");
  info->add_option("name", o->name, name_help)->required();
  info->add_option("--makehuman-dir", o->makehuman_dir, mh_help);
  info->callback([o, &result] { result.exit_code = run_info(*o); });

  CLI::App* exp = cmd->add_subcommand("export", "Write NAME.glb and NAME.template.json");
  exp->add_option("name", o->name, name_help)->required();
  exp->add_option("--out", o->out, "output directory")->required();
  exp->add_option("--makehuman-dir", o->makehuman_dir, mh_help);
  exp->callback([o, &result] { result.exit_code = run_export(*o); });
}

}  // namespace scanrig::cli
