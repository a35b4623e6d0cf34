// The one file of render/ that includes OpenImageIO (its header costs 4-5 s and pulls a copy
// of fmt; DESIGN: keep it out of headers).
#include <OpenImageIO/imageio.h>

#include <filesystem>

#include "absl/strings/str_cat.h"
#include "render/render.h"

namespace scanrig {

Status write_png(const Image& image, const std::string& path) {
  if (image.width < 1 || image.height < 1 ||
      image.pixels.size() != size_t(image.width) * image.height) {
    return absl::InvalidArgumentError(
        absl::StrCat("cannot write ", path, ": the image is empty or its pixel count is wrong"));
  }
  auto out = OIIO::ImageOutput::create(path);
  if (!out) {
    return absl::InvalidArgumentError(absl::StrCat("cannot write ", path, ": ", OIIO::geterror()));
  }
  OIIO::ImageSpec spec(image.width, image.height, 4, OIIO::TypeDesc::UINT8);
  // Our pixels are straight (unassociated) alpha, as PNG stores them: no premultiplication.
  spec.attribute("oiio:UnassociatedAlpha", 1);
  if (!out->open(path, spec)) {
    return absl::PermissionDeniedError(absl::StrCat("cannot open ", path, ": ", out->geterror()));
  }
  static_assert(sizeof(Rgba8) == 4, "Rgba8 must be 4 packed bytes");
  if (!out->write_image(OIIO::TypeDesc::UINT8, image.pixels.data()) || !out->close()) {
    return absl::InternalError(absl::StrCat("writing ", path, ": ", out->geterror()));
  }
  return absl::OkStatus();
}

StatusOr<Image> read_png(const std::string& path) {
  if (!std::filesystem::exists(path)) {
    return absl::NotFoundError(absl::StrCat("image ", path, " does not exist"));
  }
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);  // keep PNG's straight alpha as is
  auto in = OIIO::ImageInput::open(path, &config);
  if (!in) {
    return absl::InvalidArgumentError(
        absl::StrCat("cannot read image ", path, ": ", OIIO::geterror()));
  }
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width < 1 || spec.height < 1 || spec.width > 16384 || spec.height > 16384 ||
      spec.nchannels < 1) {
    return absl::InvalidArgumentError(absl::StrCat("image ", path, " has a size of ", spec.width,
                                                   " x ", spec.height, " x ", spec.nchannels));
  }
  const int channels = std::min(spec.nchannels, 4);
  std::vector<uint8_t> data(size_t(spec.width) * spec.height * channels);
  if (!in->read_image(0, 0, 0, channels, OIIO::TypeDesc::UINT8, data.data())) {
    return absl::InvalidArgumentError(absl::StrCat("reading ", path, ": ", in->geterror()));
  }
  Image image(spec.width, spec.height);
  for (size_t i = 0; i < image.pixels.size(); ++i) {
    const uint8_t* p = &data[i * channels];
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
