#include "animate/animate_result.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "io/mesh_file.h"
#include "map/image_io.h"
#include "mesh/topology.h"
#include "model/kinematics.h"
#include "model/template.h"
#include "support/test_data.h"

namespace scanrig {
namespace {

namespace fs = std::filesystem;

// A result folder as `scanrig run` leaves it (pipeline/run.cpp): report.json with the template
// and the registered pose, fitted.obj in that pose, displacement.png.
void write_result(const fs::path& dir, const Template& t, const Pose& pose) {
  fs::create_directories(dir);
  nlohmann::json report = {{"input", {{"template", t.name}}},
                           {"pose", {{"vector", pose.to_vector()}}}};
  std::ofstream(dir / "report.json") << report.dump(2);
  const Status w = write_mesh(dir / "fitted.obj", pose_mesh(t.skeleton, t.mesh, pose));
  ASSERT_TRUE(w.ok()) << w;
  DisplacementImage im;
  im.width = im.height = 128;
  im.d_m.resize(128 * 128);
  for (int y = 0; y < 128; ++y)
    for (int x = 0; x < 128; ++x) im.at(x, y) = float(0.003 * std::sin(0.3 * x + 0.2 * y));
  const Status s = write_displacement_image((dir / "displacement.png").string(), im);
  ASSERT_TRUE(s.ok()) << s;
}

TEST(AnimateResult, LoadsAResultFolderUnposesItAndWritesFrames) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  const std::string mh_dir = (data / "base_model").string();
  auto t = load_template("makehuman", mh_dir);
  ASSERT_TRUE(t.ok()) << t.status();
  Pose pose = Pose::rest(t->skeleton);
  pose.dofs[t->skeleton.dof_offset(kLShoulder)] = 0.3;
  pose.dofs[t->skeleton.dof_offset(kRKnee)] = 0.4;
  pose.root_translation = {0.1, 0.0, -0.2};
  pose.lengths_m[kThigh] *= 1.05;
  const fs::path dir = fs::path(::testing::TempDir()) / "animate_result";
  write_result(dir, *t, pose);

  auto result = load_animatable_result(dir.string(), mh_dir);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_LT(result->unpose_residual_m, 1e-5) << "inverse skinning round trip (m); the OBJ stores "
                                                "float-precision positions";
  double worst = 0;
  for (size_t i = 0; i < t->mesh.positions.size(); ++i) {
    worst = std::max(worst, distance(result->rest_control.positions[i], t->mesh.positions[i]));
  }
  EXPECT_LT(worst, 1e-5) << "the unposed fitted mesh is the template's rest mesh (m)";
  EXPECT_NEAR(result->lengths_m[kThigh], pose.lengths_m[kThigh], 1e-12) << "fitted lengths";

  const auto clip = read_bvh((data / "mocap" / "cmu_12_03.bvh").string());
  ASSERT_TRUE(clip.ok()) << clip.status();
  AnimateFilesSettings settings;
  settings.level = 1;
  settings.retarget.frame_step = 60;
  settings.pictures = 2;
  settings.picture_size = 96;
  const fs::path out = dir / "frames";
  auto report = animate_to_files(*result, *clip, out.string(), settings);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->frames, 10) << "566 frames every 60th";
  for (const std::string& f : report->files) EXPECT_TRUE(fs::exists(out / f)) << f;
  EXPECT_TRUE(fs::exists(out / "animated.glb"));
  EXPECT_TRUE(fs::exists(out / "frame_0009.png")) << "the last frame is pictured";
  auto frame = read_mesh(out / "frame_0005.ply");
  ASSERT_TRUE(frame.ok()) << frame.status();
  EXPECT_EQ(frame->vertex_count(), report->detail_vertices);
  EXPECT_TRUE(analyze_topology(*frame).closed()) << "a frame's detail surface is closed";
}

TEST(AnimateResult, MissingOrIncompleteResultsAreClearErrors) {
  const fs::path dir = fs::path(::testing::TempDir()) / "animate_result_bad";
  fs::remove_all(dir);
  EXPECT_EQ(load_animatable_result(dir.string()).status().code(), absl::StatusCode::kNotFound)
      << "no folder";
  fs::create_directories(dir);
  EXPECT_EQ(load_animatable_result(dir.string()).status().code(), absl::StatusCode::kNotFound)
      << "no report.json";
  std::ofstream(dir / "report.json") << R"({"input": {"template": "mannequin"}})";
  const auto no_pose = load_animatable_result(dir.string());
  EXPECT_EQ(no_pose.status().code(), absl::StatusCode::kFailedPrecondition) << no_pose.status();
  std::ofstream(dir / "report.json") << "{not json";
  EXPECT_EQ(load_animatable_result(dir.string()).status().code(),
            absl::StatusCode::kInvalidArgument);
  AnimateFilesSettings bad;
  bad.level = 9;
  EXPECT_FALSE(bad.validate().ok()) << "level 9";
  EXPECT_TRUE(AnimateFilesSettings{}.validate().ok()) << "defaults must be valid";
}

}  // namespace
}  // namespace scanrig
