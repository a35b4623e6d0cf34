// io_bench: read/write times of the mesh readers on real and synthetic meshes. Prints a table.
//   build-*/tests/bench/io_bench [path/to/extra.ply ...]
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "core/file_io.h"
#include "io/mesh_file.h"
#include "mesh/primitives.h"
#include "support/test_data.h"

namespace {

using scanrig::Scan;

// Best of `reps` wall times, ms.
double best_ms(int reps, const std::function<void()>& f) {
  double best = 1e300;
  for (int i = 0; i < reps; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    best = std::min(
        best,
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  return best;
}

void row(const std::string& what, int64_t v, int64_t f, double bytes, double ms) {
  std::printf("| %-44s | %9lld | %9lld | %9.2f MB | %9.2f ms |\n", what.c_str(),
              static_cast<long long>(v), static_cast<long long>(f), bytes / 1e6, ms);
}

void bench_file(const std::filesystem::path& path) {
  auto bytes = scanrig::read_file(path.string());
  if (!bytes.ok()) {
    std::printf("skip %s: %s\n", path.c_str(), std::string(bytes.status().message()).c_str());
    return;
  }
  Scan scan;
  const double ms = best_ms(5, [&] { scan = *scanrig::read_scan(path); });
  row("read_scan " + path.filename().string() + " (file)", scan.vertex_count(),
      scan.is_mesh() ? scan.mesh.face_count() : 0, static_cast<double>(bytes->size()), ms);
  if (!scan.is_mesh()) return;
  std::string drc;
  const double enc = best_ms(3, [&] { drc = *scanrig::encode_draco(scan.mesh); });
  row("  encode_draco (14-bit, level 7)", scan.vertex_count(), scan.mesh.face_count(),
      static_cast<double>(drc.size()), enc);
  const double dec = best_ms(5, [&] { scan = *scanrig::decode_draco(drc); });
  row("  decode_draco (incl. inspection, validation)", scan.vertex_count(), scan.mesh.face_count(),
      static_cast<double>(drc.size()), dec);
}

}  // namespace

int main(int argc, char** argv) {
  std::printf("| %-44s | %9s | %9s | %12s | %12s |\n", "operation", "vertices", "faces", "bytes",
              "best time");
  std::printf("|%s|\n", std::string(100, '-').c_str());
  if (auto data = scanrig::testing::shared_data_dir()) {
    bench_file(*data / "scans_fullbody/zenobia_in_chains_150k.ply");
    bench_file(*data / "scans_fullbody/zenobia_figure.drc");
    bench_file(*data / "scans_fullbody/dancing_girl_thorvaldsen.obj");
  } else {
    std::printf("../shared/data absent: real-file rows skipped\n");
  }
  // A 250k-triangle mesh, written as binary PLY, ASCII PLY and OBJ, read from memory and file.
  const scanrig::TriangleMesh torus = scanrig::torus(1.0, 0.3, 500, 250);
  const auto dir = std::filesystem::temp_directory_path() / "scanrig_io_bench";
  std::filesystem::create_directories(dir);
  struct Variant {
    const char* name;
    std::string file;
    scanrig::MeshWriteSettings settings;
  };
  scanrig::MeshWriteSettings ascii;
  ascii.ply.binary = false;
  const Variant variants[] = {{"torus 250k binary PLY", "t.ply", {}},
                              {"torus 250k ASCII PLY", "ta.ply", ascii},
                              {"torus 250k OBJ", "t.obj", {}}};
  for (const Variant& v : variants) {
    const auto path = dir / v.file;
    const double wms = best_ms(3, [&] { (void)scanrig::write_mesh(path, torus, v.settings); });
    const double size = static_cast<double>(std::filesystem::file_size(path));
    row(std::string("write ") + v.name, torus.vertex_count(), torus.face_count(), size, wms);
    const std::string bytes = *scanrig::read_file(path.string());
    const auto format = *scanrig::format_from_path(path);
    Scan scan;
    const double mem = best_ms(5, [&] { scan = *scanrig::read_scan_bytes(bytes, format); });
    row(std::string("read ") + v.name + " (bytes)", scan.vertex_count(), scan.mesh.face_count(),
        size, mem);
    const double file = best_ms(5, [&] { scan = *scanrig::read_scan(path); });
    row(std::string("read ") + v.name + " (file)", scan.vertex_count(), scan.mesh.face_count(),
        size, file);
  }
  bench_file(dir / "t.ply");
  for (int i = 1; i < argc; ++i) bench_file(argv[i]);
  std::filesystem::remove_all(dir);
  return 0;
}
