// libscanrig_oiio_plugin.so: the only code of scanrig that links OpenImageIO.
#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <exception>
#include <filesystem>

#include "imageio/oiio_plugin_api.h"

namespace {

OIIO::TypeDesc type_desc(int pixel_type) {
  switch (static_cast<scanrig::PixelType>(pixel_type)) {
    case scanrig::PixelType::kUint8:
      return OIIO::TypeDesc::UINT8;
    case scanrig::PixelType::kUint16:
      return OIIO::TypeDesc::UINT16;
    case scanrig::PixelType::kFloat:
      return OIIO::TypeDesc::FLOAT;
  }
  return OIIO::TypeDesc::UNKNOWN;
}

OIIO::ImageSpec spec_of(const scanrig::ImageBuffer& image) {
  OIIO::ImageSpec spec(image.width, image.height, image.channels,
                       type_desc(static_cast<int>(image.type)));
  for (const auto& [key, value] : image.attributes) spec.attribute(key, value);
  if (image.channels == 4) spec.attribute("oiio:UnassociatedAlpha", 1);
  return spec;
}

bool write_impl(const char* path, const scanrig::ImageBuffer& image, std::string* error) {
  const std::filesystem::path final_path(path);
  // Keep the extension on the temporary name: OIIO picks the format from it.
  std::filesystem::path tmp = final_path;
  tmp.replace_filename(final_path.stem().string() + ".partial" + final_path.extension().string());
  auto out = OIIO::ImageOutput::create(final_path.string());
  if (!out) {
    *error = "no image writer for " + final_path.string() + ": " + OIIO::geterror();
    return false;
  }
  const OIIO::TypeDesc type = type_desc(static_cast<int>(image.type));
  if (!out->open(tmp.string(), spec_of(image))) {
    *error = "cannot open " + tmp.string() + ": " + out->geterror();
    return false;
  }
  if (!out->write_image(type, image.data.data()) || !out->close()) {
    *error = "writing " + tmp.string() + ": " + out->geterror();
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    return false;
  }
  std::error_code ec;
  std::filesystem::rename(tmp, final_path, ec);
  if (ec) {
    *error = "renaming " + tmp.string() + ": " + ec.message();
    return false;
  }
  return true;
}

// The file write_impl would write, into `bytes` (through an IOProxy: the same encoder calls).
bool encode_impl(const char* extension, const scanrig::ImageBuffer& image,
                 std::vector<uint8_t>* bytes, std::string* error) {
  const std::string name = std::string("image") + extension;
  auto out = OIIO::ImageOutput::create(name);
  if (!out || !out->supports("ioproxy")) {
    *error = std::string("no in-memory image writer for ") + extension + ": " + OIIO::geterror();
    return false;
  }
  std::vector<unsigned char> buffer;
  OIIO::Filesystem::IOVecOutput proxy(buffer);
  if (!out->set_ioproxy(&proxy) || !out->open(name, spec_of(image)) ||
      !out->write_image(type_desc(static_cast<int>(image.type)), image.data.data()) ||
      !out->close()) {
    *error = "encoding " + name + ": " + out->geterror();
    return false;
  }
  bytes->assign(buffer.begin(), buffer.end());
  return true;
}

bool read_impl(const char* path, int pixel_type, int64_t max_texels, int max_channels,
               scanrig::ImageBuffer* out, std::string* error) {
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);  // keep PNG's straight alpha as stored
  auto in = OIIO::ImageInput::open(path, &config);
  if (!in) {
    *error = OIIO::geterror();
    return false;
  }
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0 ||
      static_cast<int64_t>(spec.width) * spec.height > max_texels) {
    *error = "unsupported size " + std::to_string(spec.width) + " x " +
             std::to_string(spec.height) + " x " + std::to_string(spec.nchannels);
    return false;
  }
  out->width = spec.width;
  out->height = spec.height;
  out->channels = std::min(spec.nchannels, max_channels);
  out->type = static_cast<scanrig::PixelType>(pixel_type);
  out->data.assign(out->expected_bytes(), 0);
  for (const OIIO::ParamValue& p : spec.extra_attribs) {
    out->attributes[p.name().string()] = spec.get_string_attribute(p.name().string());
  }
  if (!in->read_image(0, 0, 0, out->channels, type_desc(pixel_type), out->data.data())) {
    *error = in->geterror();
    return false;
  }
  in->close();
  return true;
}

}  // namespace

extern "C" {

__attribute__((visibility("default"))) bool scanrig_oiio_write(const char* path,
                                                               const scanrig::ImageBuffer* image,
                                                               std::string* error) {
  try {
    return write_impl(path, *image, error);
  } catch (const std::exception& e) {
    *error = e.what();
    return false;
  }
}

__attribute__((visibility("default"))) bool scanrig_oiio_encode(const char* extension,
                                                                const scanrig::ImageBuffer* image,
                                                                std::vector<uint8_t>* bytes,
                                                                std::string* error) {
  try {
    return encode_impl(extension, *image, bytes, error);
  } catch (const std::exception& e) {
    *error = e.what();
    return false;
  }
}

__attribute__((visibility("default"))) bool scanrig_oiio_read(const char* path, int pixel_type,
                                                              int64_t max_texels, int max_channels,
                                                              scanrig::ImageBuffer* out,
                                                              std::string* error) {
  try {
    return read_impl(path, pixel_type, max_texels, max_channels, out, error);
  } catch (const std::exception& e) {
    *error = e.what();
    return false;
  }
}
}
