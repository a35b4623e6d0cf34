// Runs every reader over thousands of seeded mutations of valid files (bit flips, byte
// overwrites, truncations, splices, duplicated ranges) and asserts that each gives a value or
// an error -- the in-tree, compiler-independent counterpart of the libFuzzer entries.
#include <gtest/gtest.h>

#include <chrono>
#include <iostream>
#include <random>

#include "io/draco_io.h"
#include "io/obj_io.h"
#include "io/ply_io.h"
#include "mesh/normals.h"
#include "mesh/primitives.h"
#include "mesh/subdivide.h"

namespace scanrig {
namespace {

IoLimits fuzz_limits() {
  IoLimits l;
  l.geometry.max_vertices = 1 << 20;
  l.geometry.max_faces = 1 << 18;
  return l;
}

TriangleMesh seed_mesh() {
  TriangleMesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0.5}};
  m.faces = {{0, 1, 2}, {2, 1, 3}};
  m.uvs = {{0, 0}, {0.25, 0}, {0, 0.25}, {0.5, 0.5}, {1, 0.5}, {0.5, 1}};
  m.uv_faces = {{0, 1, 2}, {5, 4, 3}};
  m = subdivide(m, 2);
  compute_vertex_normals(m);
  m.colors.assign(m.positions.size(), {10, 20, 30, 255});
  m.scalars["d"].assign(m.positions.size(), 0.5);
  return m;
}

std::string mutate(const std::string& a, const std::string& b, std::mt19937_64& rng) {
  std::string s = a;
  auto pick = [&](size_t n) { return n == 0 ? size_t{0} : static_cast<size_t>(rng() % n); };
  const int ops = 1 + static_cast<int>(rng() % 4);
  for (int o = 0; o < ops && !s.empty(); ++o) {
    switch (rng() % 6) {
      case 0:  // bit flip
        s[pick(s.size())] ^= static_cast<char>(1 << (rng() % 8));
        break;
      case 1:  // random byte, often an interesting one
        s[pick(s.size())] = static_cast<char>(
            std::array<uint8_t, 8>{0, 0xff, 0x7f, 0x80, '9', '-', ' ', '\n'}[rng() % 8]);
        break;
      case 2:  // truncate
        s.resize(pick(s.size()));
        break;
      case 3: {  // splice a piece of another valid file
        const size_t at = pick(s.size()), from = pick(b.size()), len = pick(64);
        s = s.substr(0, at) + b.substr(from, len) + s.substr(at);
        break;
      }
      case 4: {  // duplicate a range
        const size_t at = pick(s.size()), len = pick(std::min<size_t>(256, s.size() - at));
        s.insert(at, s.substr(at, len));
        break;
      }
      case 5: {  // overwrite 4 bytes with a large number (counts, indices)
        const size_t at = pick(s.size());
        const uint32_t v = static_cast<uint32_t>(rng());
        for (int i = 0; i < 4 && at + i < s.size(); ++i)
          s[at + i] = static_cast<char>(v >> (8 * i));
        break;
      }
    }
  }
  return s;
}

TEST(ReaderMutations, NoReaderCrashesOnThousandsOfMutatedFiles) {
  const TriangleMesh m = seed_mesh();
  PointCloud cloud;
  cloud.positions = m.positions;
  cloud.normals = m.normals;
  const std::vector<std::string> ply = {*write_ply(m), *write_ply(m, {.binary = false}),
                                        *write_ply(m, {.double_precision = true}),
                                        *write_ply(cloud)};
  const std::vector<std::string> obj = {*write_obj(m), *write_obj(icosphere(1))};
  const std::vector<std::string> drc = {*encode_draco(m), *encode_draco(icosphere(2)),
                                        *encode_draco(cloud),
                                        *encode_draco(m, {.compression_level = 0})};
  const IoLimits limits = fuzz_limits();
  std::mt19937_64 rng(2024);
  int64_t accepted = 0, rejected = 0;
  // Draco's decoder is much slower per input than the text/binary parsers (entropy decoding
  // up to the claimed counts), so it gets fewer mutations per seed.
  auto run = [&](const std::vector<std::string>& seeds, int kPerSeed, auto&& reader) {
    const auto t0 = std::chrono::steady_clock::now();
    for (size_t i = 0; i < seeds.size(); ++i) {
      for (int k = 0; k < kPerSeed; ++k) {
        const std::string input = mutate(seeds[i], seeds[(i + 1) % seeds.size()], rng);
        const bool ok = reader(input);
        (ok ? accepted : rejected) += 1;
      }
    }
    std::cout << seeds.size() * kPerSeed << " mutations in "
              << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()
              << " s\n";
  };
  run(ply, 600, [&](const std::string& s) { return read_ply(s, limits).ok(); });
  run(obj, 600, [&](const std::string& s) { return read_obj(s, limits).ok(); });
  run(drc, 120, [&](const std::string& s) { return decode_draco(s, limits).ok(); });
  // Reaching here is the assertion (no crash, no sanitizer report in sanitizer builds). Both
  // outcomes must occur, else the mutations are not exercising the parsers.
  EXPECT_GT(rejected, 1000) << "mutations were too gentle to be rejected";
  EXPECT_GT(accepted, 10) << "mutations never produced a readable file";
  std::cout << "mutated inputs: " << accepted << " accepted, " << rejected << " rejected\n";
}

}  // namespace
}  // namespace scanrig
