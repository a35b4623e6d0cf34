// PNG files of the report pictures through the imageio plug-in (OpenImageIO, loaded on first
// use; see imageio/image_file.h).
#include <cstring>

#include "absl/strings/str_cat.h"
#include "imageio/image_file.h"
#include "render/render.h"

namespace scanrig {

Status write_png(const Image& image, const std::string& path) {
  if (image.width < 1 || image.height < 1 ||
      image.pixels.size() != size_t(image.width) * image.height) {
    return absl::InvalidArgumentError(
        absl::StrCat("cannot write ", path, ": the image is empty or its pixel count is wrong"));
  }
  static_assert(sizeof(Rgba8) == 4, "Rgba8 must be 4 packed bytes");
  // Our pixels are straight (unassociated) alpha, as PNG stores them: no premultiplication.
  ImageBuffer buffer = ImageBuffer::make(image.width, image.height, 4, PixelType::kUint8);
  std::memcpy(buffer.data.data(), image.pixels.data(), buffer.data.size());
  return write_image_file(path, buffer);
}

StatusOr<Image> read_png(const std::string& path) {
  ImageReadLimits limits;
  limits.max_texels = int64_t{16384} * 16384;
  limits.max_channels = 4;
  SCANRIG_ASSIGN_OR_RETURN(const ImageBuffer buffer,
                           read_image_file(path, PixelType::kUint8, limits));
  const int channels = buffer.channels;
  Image image(buffer.width, buffer.height);
  for (size_t i = 0; i < image.pixels.size(); ++i) {
    const uint8_t* p = &buffer.data[i * channels];
    Rgba8& q = image.pixels[i];
    if (channels >= 3) {
      q = {p[0], p[1], p[2], channels == 4 ? p[3] : uint8_t{255}};
    } else {
      q = {p[0], p[0], p[0], channels == 2 ? p[1] : uint8_t{255}};
    }
  }
  return image;
}

}  // namespace scanrig
