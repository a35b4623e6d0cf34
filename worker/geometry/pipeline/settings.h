#pragma once
// The settings of every stage in one struct, and their JSON overrides. This is the one place
// where a job's "settings" document (from `scanrig run --settings`, or a SubmitJob request)
// becomes stage settings, so the proto side only ever passes JSON through.
#include <string>
#include <string_view>

#include "core/status.h"
#include "fit/fit.h"
#include "io/scan_extent.h"
#include "map/map_scan.h"
#include "map/residual_layer.h"
#include "map/vector_displacement.h"
#include "metrics/surface_distance.h"
#include "pipeline/export.h"
#include "pipeline/garment_choice.h"
#include "pipeline/verdict.h"
#include "reconstruct/reconstruct.h"
#include "register/register.h"

namespace scanrig {

struct PipelineSettings {
  ScanExtentSettings extent;  ///< far outliers cut, absurd extents refused, at decode
  RegisterSettings registration;
  FitSettings fit;
  MapSettings map;
  /// The optional vector map baked beside the scalar one and its levels evaluated.
  VectorDisplacementSettings vector_displacement;
  ResidualSettings residual;      ///< the scan surface outside every normal volume
  GarmentChoiceSettings garment;  ///< when a garment variant of the template is tried
  /// Uniform levels reconstructed and evaluated: 0..max_level (the paper's tables: 0-4).
  int max_level = 4;
  AdaptiveSettings adaptive;
  bool adaptive_enabled = true;
  MetricSettings metrics;
  ExportSettings export_settings;  ///< JSON section "export"
  VerdictSettings verdict;         ///< when the job is a poor fit (report.json "poor_fit")

  Status validate() const;
};

/// Applies overrides such as {"fit": {"lambda": 0.5, "mode": "cicp"}, "map": {"resolution":
/// 1024}, "max_level": 3} to `settings`. Unknown sections or keys, and values of the wrong type,
/// are InvalidArgument naming the key; the result is validated.
Status apply_settings_json(std::string_view json, PipelineSettings* settings);

/// Every setting with its current value, as a JSON document of the same shape.
std::string settings_to_json(const PipelineSettings& settings);

}  // namespace scanrig
