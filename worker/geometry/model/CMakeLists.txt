# Module model: templates, skeleton, landmarks (TEMPLATE_FORMAT.md, LANDMARKS.md, docs/pipeline.md).
scanrig_library(scanrig_model
  SOURCES skeleton.cpp kinematics.cpp landmarks.cpp anatomical_dofs.cpp
          mannequin.cpp mannequin_body.cpp mannequin_weights.cpp
          template.cpp template_io.cpp template_cache.cpp makehuman_import.cpp
  DEPS scanrig_mesh scanrig_core absl::strings
  PRIVATE_DEPS nlohmann_json::nlohmann_json OpenMeshCore spdlog::spdlog
               TinyGLTF::TinyGLTF)
