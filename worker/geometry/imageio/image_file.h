#pragma once
// Image files in any format OpenImageIO knows (PNG 8/16-bit, EXR float, TIFF, ...), read and
// written without linking OpenImageIO into the binary.
//
// Why a plug-in: a binary linked to OpenImageIO loads ~260 shared libraries (ffmpeg, openvdb,
// ...) at start-up: 0.4 s of CPU and ~130 MB RSS per process, paid by every `scanrig` command
// and every worker child even when no image is touched -- more than the whole budget of a
// `scanrig fit` run. So OpenImageIO lives in libscanrig_oiio_plugin.so, which this module
// dlopen()s the first time an image is read or written.
//
//   ImageBuffer img = ImageBuffer::make(2048, 2048, 1, PixelType::kUint16);
//   img.attributes["scanrig:scale_m"] = "1e-6";
//   SCANRIG_RETURN_IF_ERROR(write_image_file("displacement.png", img));
//
// The plug-in is found at $SCANRIG_OIIO_PLUGIN, else beside the executable, else where the
// build put it.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/status.h"

namespace scanrig {

enum class PixelType : int { kUint8 = 0, kUint16 = 1, kFloat = 2 };

constexpr int pixel_type_bytes(PixelType type) {
  return type == PixelType::kUint8 ? 1 : (type == PixelType::kUint16 ? 2 : 4);
}

/// Interleaved pixels, row-major from the top-left corner.
struct ImageBuffer {
  int width = 0, height = 0, channels = 0;
  PixelType type = PixelType::kUint8;
  std::vector<uint8_t> data;  ///< width * height * channels * pixel_type_bytes(type) bytes
  /// Metadata: written as the format allows (PNG text chunks, EXR header attributes).
  std::map<std::string, std::string> attributes;

  static ImageBuffer make(int width, int height, int channels, PixelType type) {
    ImageBuffer image;
    image.width = width;
    image.height = height;
    image.channels = channels;
    image.type = type;
    image.data.assign(image.expected_bytes(), 0);
    return image;
  }
  // Inline: the OpenImageIO plug-in uses it too and links nothing of ours.
  size_t expected_bytes() const {
    if (width <= 0 || height <= 0 || channels <= 0) return 0;
    return static_cast<size_t>(width) * height * channels * pixel_type_bytes(type);
  }
};

struct ImageReadLimits {
  int64_t max_texels = int64_t{16384} * 16384;
  /// Texels per byte of the file at most: deflate (PNG, EXR's zip) expands one byte to at most
  /// 1032, so a few hundred bytes declaring a 16384^2 image (2 GB decoded, found by
  /// fuzz_displacement) are refused before anything is allocated.
  double max_texels_per_file_byte = 1032;
  int max_channels = 4;  ///< more are dropped
};

/// Writes `image` in the format of the path's extension. The file appears complete or not at
/// all (written to a temporary name, then renamed).
Status write_image_file(const std::string& path, const ImageBuffer& image);

/// The bytes write_image_file would write for a file with this extension (".png"), kept in
/// memory: for a file that is also embedded elsewhere (a glb's texture), encoded once.
StatusOr<std::vector<uint8_t>> encode_image(const std::string& extension, const ImageBuffer& image);

/// Loads the plug-in now rather than at the first image read or write, and says whether it is
/// usable. Its dlopen() of OpenImageIO's libraries takes ~0.4 s of CPU, during which every
/// thread start in the process waits (glibc's dynamic-linker lock): a process that will write
/// images can load it on a thread of its own while the rest of it starts no threads.
Status load_image_plugin();

/// Reads the first subimage converted to `type`; NotFound, InvalidArgument for bad files.
StatusOr<ImageBuffer> read_image_file(const std::string& path, PixelType type,
                                      const ImageReadLimits& limits = {});

}  // namespace scanrig
