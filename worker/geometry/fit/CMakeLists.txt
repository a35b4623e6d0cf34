# Module fit: paper section 4 (docs/pipeline.md, "fit"): the shape-constrained deformable model in
# face-based frames and robust point matching with deterministic annealing.
scanrig_library(scanrig_fit
  SOURCES fit.cpp scan_levels.cpp matcher.cpp anneal.cpp fit_step.cpp fold_guard.cpp
          surface_refine.cpp shape_model.cpp mesh_quality.cpp
  DEPS scanrig_mesh scanrig_core scanrig_settings
  PRIVATE_DEPS Eigen3::Eigen nanoflann::nanoflann spdlog::spdlog Threads::Threads)
