#pragma once
// Shared inputs of the export tests: the mannequin with a pelt chart, a rippled displacement
// image.
#include "map/displacement_image.h"
#include "model/template.h"

namespace scanrig::testing {

/// The built-in mannequin, given a pelt chart (test_pelt.h) if it has none.
Template mannequin_with_chart();

/// A size x size displacement image of ripples: 4 mm amplitude, periods of 31 and 42 texels.
DisplacementImage ripple_map(int size);

}  // namespace scanrig::testing
