#include "map/image_io.h"

#include <OpenImageIO/imageio.h>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <optional>
#include <vector>

namespace scanrig {
namespace {

enum class Format { kPng, kExr, kUnknown };

Format format_of(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".png") return Format::kPng;
  if (ext == ".exr") return Format::kExr;
  return Format::kUnknown;
}

std::string number(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::optional<double> parse_number(const std::string& s) {
  if (s.empty()) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end == s.c_str() || !std::isfinite(v)) return std::nullopt;
  return v;
}

// "scanrig displacement: offset_m=...; scale_m=...; quantisation_error_m=..."
std::optional<double> from_description(const std::string& desc, const std::string& key) {
  const std::string tag = key + "=";
  const size_t at = desc.find(tag);
  if (at == std::string::npos) return std::nullopt;
  const size_t end = desc.find(';', at);
  return parse_number(desc.substr(
      at + tag.size(), end == std::string::npos ? std::string::npos : end - at - tag.size()));
}

Status write_impl(const std::string& path, const DisplacementImage& image) {
  const Format format = format_of(path);
  if (format == Format::kUnknown) {
    return absl::InvalidArgumentError("displacement image " + path +
                                      ": unsupported extension (use .png or .exr)");
  }
  if (image.empty() || image.d_m.size() != static_cast<size_t>(image.width) * image.height) {
    return absl::InvalidArgumentError("displacement image " + path +
                                      ": empty or inconsistent size");
  }
  DisplacementImage q = image;
  const std::vector<uint16_t> codes = quantise(q);
  auto out = OIIO::ImageOutput::create(path);
  if (!out) {
    return absl::InternalError("displacement image " + path + ": " + OIIO::geterror());
  }
  OIIO::ImageSpec spec(image.width, image.height, 1,
                       format == Format::kPng ? OIIO::TypeDesc::UINT16 : OIIO::TypeDesc::FLOAT);
  spec.attribute("scanrig:offset_m", number(q.offset_m));
  spec.attribute("scanrig:scale_m", number(q.scale_m));
  spec.attribute("scanrig:quantisation_error_m", number(q.quantisation_error_m));
  spec.attribute("ImageDescription",
                 "scanrig displacement: offset_m=" + number(q.offset_m) +
                     "; scale_m=" + number(q.scale_m) +
                     "; quantisation_error_m=" + number(q.quantisation_error_m));
  if (format == Format::kExr) spec.attribute("compression", "zip");
  if (!out->open(path, spec)) {
    return absl::InternalError("displacement image " + path + ": " + out->geterror());
  }
  const bool ok = format == Format::kPng
                      ? out->write_image(OIIO::TypeDesc::UINT16, codes.data())
                      : out->write_image(OIIO::TypeDesc::FLOAT, image.d_m.data());
  if (!ok) {
    const std::string err = out->geterror();
    out->close();
    return absl::InternalError("displacement image " + path + ": " + err);
  }
  if (!out->close()) {
    return absl::InternalError("displacement image " + path + ": " + out->geterror());
  }
  return absl::OkStatus();
}

StatusOr<DisplacementImage> read_impl(const std::string& path, const DisplacementImage* fallback) {
  const Format format = format_of(path);
  if (format == Format::kUnknown) {
    return absl::InvalidArgumentError("displacement image " + path +
                                      ": unsupported extension (use .png or .exr)");
  }
  if (!std::filesystem::exists(path)) {
    return absl::NotFoundError("displacement image " + path + ": no such file");
  }
  auto in = OIIO::ImageInput::open(path);
  if (!in)
    return absl::InvalidArgumentError("displacement image " + path + ": " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  constexpr int64_t kMaxTexels = int64_t{16384} * 16384;
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0 ||
      static_cast<int64_t>(spec.width) * spec.height > kMaxTexels) {
    return absl::InvalidArgumentError("displacement image " + path + ": bad size " +
                                      std::to_string(spec.width) + "x" +
                                      std::to_string(spec.height));
  }
  DisplacementImage image;
  image.width = spec.width;
  image.height = spec.height;
  const std::string desc = spec.get_string_attribute("ImageDescription");
  auto meta = [&](const std::string& key) -> std::optional<double> {
    if (auto v = parse_number(spec.get_string_attribute("scanrig:" + key))) return v;
    return from_description(desc, key);
  };
  const size_t n = static_cast<size_t>(image.width) * image.height;
  if (format == Format::kExr) {
    image.d_m.resize(n);
    if (!in->read_image(0, 0, 0, 1, OIIO::TypeDesc::FLOAT, image.d_m.data())) {
      return absl::InvalidArgumentError("displacement image " + path + ": " + in->geterror());
    }
    image.offset_m = meta("offset_m").value_or(0);
    image.scale_m = meta("scale_m").value_or(0);
    image.quantisation_error_m = meta("quantisation_error_m").value_or(0.5 * image.scale_m);
    for (float v : image.d_m) {
      if (!std::isfinite(v)) {
        return absl::InvalidArgumentError("displacement image " + path + ": non-finite texel");
      }
    }
  } else {
    std::vector<uint16_t> codes(n);
    if (!in->read_image(0, 0, 0, 1, OIIO::TypeDesc::UINT16, codes.data())) {
      return absl::InvalidArgumentError("displacement image " + path + ": " + in->geterror());
    }
    std::optional<double> offset = meta("offset_m"), scale = meta("scale_m");
    if ((!offset || !scale) && fallback) {
      offset = fallback->offset_m;
      scale = fallback->scale_m;
    }
    if (!offset || !scale || *scale < 0) {
      return absl::InvalidArgumentError(
          "displacement image " + path +
          ": no scanrig:offset_m / scanrig:scale_m metadata (was it saved by a tool that drops "
          "PNG text chunks? pass the original image's quantisation)");
    }
    image.offset_m = *offset;
    image.scale_m = *scale;
    image.quantisation_error_m = 0.5 * image.scale_m;
    dequantise(image, codes);
  }
  in->close();
  return image;
}

}  // namespace

// OIIO reports through geterror(), but a dependency's stray exception must not cross our
// module boundary.
Status write_displacement_image(const std::string& path, const DisplacementImage& image) {
  try {
    return write_impl(path, image);
  } catch (const std::exception& e) {
    return absl::InternalError("displacement image " + path + ": " + e.what());
  }
}

StatusOr<DisplacementImage> read_displacement_image(const std::string& path,
                                                    const DisplacementImage* fallback) {
  try {
    return read_impl(path, fallback);
  } catch (const std::exception& e) {
    return absl::InternalError("displacement image " + path + ": " + e.what());
  }
}

}  // namespace scanrig
