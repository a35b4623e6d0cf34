# The stages chained: what `scanrig run` and the worker's job runner execute. The level table
# comes out typed as the job's contract has it (scanrig_contract: plain C++, no gRPC).
scanrig_library(scanrig_pipeline
  SOURCES run.cpp report_json.cpp export.cpp verdict.cpp garment_choice.cpp wrap_control.cpp
  DEPS scanrig_core scanrig_render scanrig_settings scanrig_contract
  PRIVATE_DEPS scanrig_io scanrig_model scanrig_register scanrig_fit scanrig_map
               scanrig_map_image_io scanrig_imageio scanrig_reconstruct scanrig_metrics scanrig_animate_export
               nlohmann_json::nlohmann_json spdlog::spdlog absl::strings)

# Every stage's settings with their validation, and the job's settings document, without the
# stages' algorithms: what the front end links to check a job's settings at submit. Each
# stage keeps its <stage>_settings.cpp in its own folder.
scanrig_library(scanrig_settings
  SOURCES settings.cpp export_settings.cpp verdict_settings.cpp garment_choice_settings.cpp
          ${SCANRIG_GEOMETRY_ROOT}/io/scan_extent_settings.cpp
          ${SCANRIG_GEOMETRY_ROOT}/register/register_settings.cpp
          ${SCANRIG_GEOMETRY_ROOT}/fit/fit_settings.cpp
          ${SCANRIG_GEOMETRY_ROOT}/map/map_settings.cpp
          ${SCANRIG_GEOMETRY_ROOT}/reconstruct/adaptive_settings.cpp
          ${SCANRIG_GEOMETRY_ROOT}/metrics/metric_settings.cpp
  DEPS scanrig_core
  PRIVATE_DEPS nlohmann_json::nlohmann_json absl::strings)
