# Module synth: synthetic subjects with ground truth (synth.h).
scanrig_library(scanrig_synth
  SOURCES synth.cpp garment.cpp
  DEPS scanrig_model scanrig_mesh scanrig_core
  PRIVATE_DEPS scanrig_io absl::strings nlohmann_json::nlohmann_json spdlog::spdlog)
