#pragma once
// glTF files loaded by the clients a user has: three.js in headless Chromium
// (deploy/threejs-load.sh) and assimp (Debian's assimp-utils).
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

namespace scanrig::testing {

/// Why three.js cannot be run here ("chromium is not installed", ...), or empty if it can. Only
/// a genuinely absent browser is a reason to skip: deploy/install-deps.sh installs it.
std::string threejs_missing();

/// Runs deploy/threejs-load.sh on `files` (pinned three and puppeteer-core, installed into this
/// build dir's tools/threejs on first use): each loads with GLTFLoader and DRACOLoader, plays
/// its first animation and renders, with no console error or warning.
::testing::AssertionResult loads_in_threejs(const std::vector<std::filesystem::path>& files);

/// Why assimp cannot be run here, or empty if it can.
std::string assimp_missing();

/// What `assimp info FILE` reports about a file it read.
struct AssimpInfo {
  int meshes = -1;
  int vertices = -1;
  int faces = -1;
  int bones = -1;
  int animations = -1;
  int animation_channels = -1;
};

/// `assimp info FILE` (with assimp's default post-processing, or `raw`: none): exit status 0 and
/// the counts it prints; a failure with its output if it could not read the file.
::testing::AssertionResult read_by_assimp(const std::filesystem::path& file, AssimpInfo* info,
                                          bool raw = false);

/// read_by_assimp with and without post-processing, and the raw import's counts agree with the
/// file's glTF JSON: a mesh per primitive, the vertices and triangles of the primitives, the
/// skin's joints on each of them and the animations' rotation channels. (Post-processing joins
/// identical vertices, such as those Draco's edgebreaker splits at non-manifold points.)
::testing::AssertionResult assimp_reads_as_written(const std::filesystem::path& file);

/// Every file read by assimp as written and loaded by three.js (both checked with EXPECT). Returns
/// what could not be run for want of a tool ("" when both ran): the caller skips with it.
std::string expect_clients_load(const std::vector<std::filesystem::path>& files);

}  // namespace scanrig::testing
