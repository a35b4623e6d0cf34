#pragma once
// The Khronos glTF-Validator in tests: every exported .glb must pass with 0 errors.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json_fwd.hpp>
#include <string>

namespace scanrig::testing {

/// Runs deploy/gltf-validator.sh on `path`. The script installs the pinned npm package into
/// this build dir (tools/gltf-validator) on first use; without node/npm or registry access it
/// exits 2 and this fails (CI has both): a validation that did not run is not a pass.
::testing::AssertionResult passes_gltf_validator(const std::filesystem::path& path);

/// Runs `cmd` through the shell with its output into a log under the test temp dir, named by
/// `log_name` and this process's id: ctest runs the tests of one binary as parallel processes
/// sharing that dir, and two of them validating files of the same name once read each other's
/// half-written logs. The exit status (-1 if it did not exit) and the output.
int run_logged(const std::string& cmd, const std::string& log_name, std::string* output);

/// passes_gltf_validator, and the validator reported no warnings either.
::testing::AssertionResult passes_gltf_validator_without_warnings(
    const std::filesystem::path& path);

/// passes_gltf_validator_without_warnings on `path` and, where it has Draco-compressed
/// primitives, on its decompressed copy too (decompress_draco_glb, removed afterwards): the
/// validator cannot look into Draco buffers, where zero-weight joint references or unnormalised
/// normals would hide.
::testing::AssertionResult passes_gltf_validator_decompressed(const std::filesystem::path& path);

/// The JSON chunk of a .glb (12-byte header, then chunk length, type "JSON", text), read
/// directly; a discarded value if the file is not a glb.
nlohmann::json glb_json_chunk(const std::filesystem::path& path);

/// The binary chunk of a .glb (the one buffer's bytes); empty if there is none.
std::string glb_binary_chunk(const std::filesystem::path& path);

/// The glb at `path` with every KHR_draco_mesh_compression primitive decoded into plain
/// accessors of the types the glTF accessors declare (and the extension removed), written
/// beside it as <stem>.decoded.glb, whose path is returned; the validator cannot look into
/// Draco buffers, so a compressed file is validated through this. Empty on failure (`error`).
std::filesystem::path decompress_draco_glb(const std::filesystem::path& path, std::string* error);

}  // namespace scanrig::testing
