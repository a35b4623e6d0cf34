#pragma once
// Displacement images on disk (paper section 5, Fig. 10; section 6.3 editing), through
// OpenImageIO. This is its own small library (scanrig_map_image_io) because a binary linked to
// OIIO loads ~260 shared libraries (0.4 s of CPU) at start-up: only binaries that write images pay.
//
//   .png  single-channel 16-bit: d = offset_m + q * scale_m, q in [0, 65535]
//   .exr  single-channel 32-bit float: d in metres directly
// Both carry the metadata "scanrig:offset_m", "scanrig:scale_m" and
// "scanrig:quantisation_error_m" (decimal strings), repeated in ImageDescription so that tools
// which keep only the description (image editors) still round-trip.
#include <cstdint>
#include <string>
#include <vector>

#include "core/status.h"
#include "map/displacement_image.h"
#include "map/vector_displacement.h"

namespace scanrig {

/// Writes by extension (.png or .exr). The PNG's quantisation is taken from the image's range
/// (as quantise() does); the image's own offset/scale fields are not required to be set.
Status write_displacement_image(const std::string& path, const DisplacementImage& image);

/// The bytes of the .png write_displacement_image writes, in memory: the pipeline writes them
/// as displacement.png and embeds the same bytes in avatar.glb, encoding once.
StatusOr<std::vector<uint8_t>> encode_displacement_png(const DisplacementImage& image);

/// Reads a .png (any bit depth: 8-bit values are widened as q = 257 v) or .exr written by
/// write_displacement_image or edited by another tool; only the first channel is used. A PNG
/// without scanrig metadata takes offset/scale from `fallback` if given, else is rejected.
StatusOr<DisplacementImage> read_displacement_image(const std::string& path,
                                                    const DisplacementImage* fallback = nullptr);

/// Writes a vector displacement map (map/vector_displacement.h) as a 3-channel 32-bit float
/// .exr: channels R, G, B hold the offsets along t and b and d along nc (metres), described in
/// the "scanrig:channels" attribute.
Status write_vector_displacement_image(const std::string& path,
                                       const VectorDisplacementImage& image);

}  // namespace scanrig
