# The stages chained: what `scanrig run` and the worker's child process execute.
scanrig_library(scanrig_pipeline
  SOURCES run.cpp settings.cpp report_json.cpp export.cpp verdict.cpp
  DEPS scanrig_core scanrig_render
  PRIVATE_DEPS scanrig_io scanrig_model scanrig_register scanrig_fit scanrig_map
               scanrig_map_image_io scanrig_reconstruct scanrig_metrics scanrig_animate_export
               nlohmann_json::nlohmann_json spdlog::spdlog absl::strings)
