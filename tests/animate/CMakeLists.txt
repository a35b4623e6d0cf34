# Tests of animate.
scanrig_test(animate_test SOURCES bvh_test.cpp retarget_test.cpp animate_detail_test.cpp foot_contact_test.cpp
                          loop_clip_test.cpp walk_clips.cpp gait_cycle_test.cpp
                          test_pelt.cpp
             LIBS scanrig_animate scanrig_model Eigen3::Eigen)

# The rigged export, checked by the Khronos glTF-Validator (deploy/gltf-validator.sh installs it
# from npm into this build dir on first use; without node/npm the test fails, it does not skip),
# read by assimp and loaded by three.js in headless Chromium (deploy/threejs-load.sh; skipped only
# where chromium or assimp is not installed).
scanrig_test(animate_export_test SOURCES export_glb_test.cpp animate_result_test.cpp normal_map_test.cpp test_pelt.cpp
                     gltf_validator.cpp gltf_clients.cpp export_fixtures.cpp standard_gltf.cpp
             LIBS scanrig_animate_export scanrig_model scanrig_io scanrig_map_image_io
                  scanrig_reconstruct scanrig_mesh TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json
                  draco::draco scanrig_render)
target_compile_definitions(animate_export_test PRIVATE SCANRIG_BINARY_DIR="${CMAKE_BINARY_DIR}")

# The mannequin's robe variant posed by the walk clips: closed, manifold, the robe outside the
# body.
scanrig_test(animate_robe_walk_test SOURCES robe_walk_test.cpp
             LIBS scanrig_animate scanrig_model scanrig_mesh)
