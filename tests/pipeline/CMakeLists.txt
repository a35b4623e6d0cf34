# Tests of pipeline: report.json serialisation.
scanrig_test(pipeline_report_json_test SOURCES report_json_test.cpp
  LIBS scanrig_pipeline scanrig_register scanrig_model nlohmann_json::nlohmann_json)

# The garment decision (pipeline/garment_choice.h) on hand-made residual layers.
scanrig_test(pipeline_garment_choice_test SOURCES garment_choice_test.cpp
  LIBS scanrig_pipeline scanrig_settings scanrig_model)

# The whole run_pipeline on a small synthetic subject and its export stage (every glb checked by
# the Khronos glTF-Validator, installed by deploy/gltf-validator.sh into this build dir, read by
# assimp and loaded by three.js in headless Chromium, deploy/threejs-load.sh).
scanrig_test(pipeline_run_test
  SOURCES run_pipeline_test.cpp ../animate/gltf_validator.cpp ../animate/gltf_clients.cpp
  LIBS scanrig_pipeline scanrig_animate_export scanrig_synth scanrig_model scanrig_render
       scanrig_mesh nlohmann_json::nlohmann_json)
target_compile_definitions(pipeline_run_test PRIVATE SCANRIG_BINARY_DIR="${CMAKE_BINARY_DIR}")

# `scanrig run` then `scanrig animate` through the CLI binary, for both templates.
scanrig_test(pipeline_cli_test
  SOURCES cli_run_animate_test.cpp ../animate/gltf_validator.cpp ../animate/gltf_clients.cpp
  LIBS scanrig_synth scanrig_model scanrig_io scanrig_mesh scanrig_render
       nlohmann_json::nlohmann_json)
target_compile_definitions(pipeline_cli_test PRIVATE SCANRIG_BINARY_DIR="${CMAKE_BINARY_DIR}"
                                                     SCANRIG_CLI_EXE="$<TARGET_FILE:scanrig>")
add_dependencies(pipeline_cli_test scanrig)

# The level-3 acceptance targets on one 250k-triangle subject per template (the batch of 10 is
# tests/bench/subjects_bench).
scanrig_test(pipeline_subject_levels_test SOURCES subject_levels_test.cpp
  LIBS scanrig_pipeline scanrig_synth scanrig_model nlohmann_json::nlohmann_json)

# A shared statue (../shared/data/scans_fullbody, skipped where absent) and a synthetic subject
# through run_pipeline, and avatar.glb read as standard glTF, skinned into the registered pose and
# rendered beside the scan.
scanrig_test(pipeline_statue_render_test
  SOURCES statue_render_test.cpp ../animate/standard_gltf.cpp ../animate/gltf_validator.cpp
  LIBS scanrig_pipeline scanrig_animate_export scanrig_synth scanrig_model scanrig_render scanrig_io
       scanrig_mesh
       scanrig_map_image_io draco::draco nlohmann_json::nlohmann_json)
target_compile_definitions(pipeline_statue_render_test PRIVATE SCANRIG_BINARY_DIR="${CMAKE_BINARY_DIR}")

# Scans whose cost must stay bounded (mutated Draco files in data/) and the poor-fit early stop.
scanrig_test(pipeline_hostile_scan_test SOURCES hostile_scan_test.cpp
  LIBS scanrig_pipeline scanrig_synth scanrig_model nlohmann_json::nlohmann_json)
target_compile_definitions(pipeline_hostile_scan_test
  PRIVATE SCANRIG_TEST_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
