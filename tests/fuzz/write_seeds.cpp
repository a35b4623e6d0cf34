// Writes the fuzzers' seed corpora (tests/fuzz/corpus/<target>/) with the project's own writers,
// small enough that libFuzzer mutates them quickly:
//   build/tests/fuzz/fuzz_write_seeds tests/fuzz/corpus
// The committed corpus is this program's output; rerun it when a writer's format changes.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/file_io.h"
#include "io/draco_io.h"
#include "io/obj_io.h"
#include "io/ply_io.h"
#include "map/image_io.h"
#include "mesh/normals.h"
#include "mesh/primitives.h"
#include "model/landmarks.h"
#include "model/template.h"
#include "pipeline/settings.h"
#include "scanrig/v1/job_service.pb.h"
#include "support/tiny_bvh.h"

namespace fs = std::filesystem;
using namespace scanrig;

namespace {

bool put(const fs::path& dir, const std::string& name, const std::string& bytes) {
  fs::create_directories(dir);
  std::ofstream out(dir / name, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return static_cast<bool>(out);
}

template <typename T>
bool put_or_report(const fs::path& dir, const std::string& name, const StatusOr<T>& bytes) {
  if (!bytes.ok()) {
    std::fprintf(stderr, "%s: %s\n", name.c_str(), std::string(bytes.status().message()).c_str());
    return false;
  }
  return put(dir, name, *bytes);
}

std::string file_bytes(const fs::path& path) { return read_file(path.string()).value_or(""); }

LandmarkSet some_landmarks() {
  LandmarkSet set;
  double y = 0.1;
  for (const LandmarkInfo& info : landmark_vocabulary()) {
    if (!info.required) continue;
    set.points[std::string(info.name)] = {0.1, y, 0.02};
    y += 0.12;
  }
  set.rays["nose_tip"] = {{0, 1.7, 1.0}, {0, 0, -1}};
  return set;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR\n", argv[0]);
    return 2;
  }
  const fs::path root = argv[1];
  bool ok = true;

  TriangleMesh mesh = icosphere(1, 0.5);  // 80 triangles
  compute_vertex_normals(mesh);
  mesh.colors.assign(mesh.positions.size(), {200, 120, 90, 255});
  PointCloud cloud{mesh.positions, mesh.normals, mesh.colors};

  ok &= put_or_report(root / "draco", "mesh.drc", encode_draco(mesh));
  ok &= put_or_report(root / "draco", "points.drc", encode_draco(cloud));
  ok &= put_or_report(root / "ply", "binary.ply", write_ply(mesh));
  ok &= put_or_report(root / "ply", "ascii.ply", write_ply(mesh, {.binary = false}));
  ok &= put_or_report(root / "ply", "points.ply", write_ply(cloud, {.binary = false}));
  ok &= put_or_report(root / "obj", "mesh.obj", write_obj(mesh));

  const LandmarkSet landmarks = some_landmarks();
  ok &= put(root / "landmarks", "landmarks.json", landmarks_to_json(landmarks));

  PipelineSettings defaults;
  ok &= put(root / "settings", "defaults.json", settings_to_json(defaults));
  ok &= put(root / "settings", "overrides.json",
            R"({"fit": {"lambda": 0.5, "mode": "cicp"}, "map": {"resolution": 1024},)"
            R"( "extent": {"max_extent_m": 4}, "max_level": 3})");

  ok &= put(root / "bvh", "tiny.bvh", scanrig::testing::kTinyBvh);

  DisplacementImage image;
  image.width = image.height = 8;
  for (int i = 0; i < 64; ++i) image.d_m.push_back(1e-3f * static_cast<float>(i % 9 - 4));
  const fs::path scratch = fs::temp_directory_path() / "scanrig_seed_images";
  fs::create_directories(scratch);
  for (const char* ext : {".png", ".exr"}) {
    const fs::path file = scratch / (std::string("d") + ext);
    if (Status s = write_displacement_image(file.string(), image); !s.ok()) {
      std::fprintf(stderr, "%s: %s\n", ext, std::string(s.message()).c_str());
      ok = false;
      continue;
    }
    // fuzz_displacement's first byte picks the extension: odd = EXR, even = PNG.
    ok &= put(root / "displacement", std::string("d") + ext,
              std::string(1, ext == std::string(".exr") ? '\x01' : '\x00') + file_bytes(file));
  }

  // A template as fuzz_template splits it: 2 bytes of sidecar length, the sidecar, the glb.
  auto tmpl = load_template("mannequin");
  if (tmpl.ok() && write_template(*tmpl, scratch.string()).ok()) {
    const std::string sidecar = file_bytes(scratch / (tmpl->name + ".template.json"));
    const std::string glb = file_bytes(scratch / (tmpl->name + ".glb"));
    if (sidecar.size() < 65536) {
      const char len[2] = {static_cast<char>(sidecar.size() & 0xff),
                           static_cast<char>(sidecar.size() >> 8)};
      ok &= put(root / "template", "mannequin.bin", std::string(len, 2) + sidecar + glb);
    }
  } else {
    std::fprintf(stderr, "template: %s\n", std::string(tmpl.status().message()).c_str());
    ok = false;
  }

  v1::SubmitJobHeader header;
  header.set_template_name("mannequin");
  header.set_landmarks_json(landmarks_to_json(landmarks));
  header.set_settings_json(R"({"map": {"resolution": 1024}})");
  header.set_scan_size(35590);
  header.set_scan_sha256(std::string(64, 'a'));
  header.set_idempotency_key("booth-7-capture-0042");
  ok &= put(root / "submit_header", "header.pb", header.SerializeAsString());

  fs::remove_all(scratch);
  std::printf("%s seeds in %s\n", ok ? "wrote" : "FAILED to write some", root.c_str());
  return ok ? 0 : 1;
}
