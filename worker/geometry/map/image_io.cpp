#include "map/image_io.h"

#include "imageio/image_file.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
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

// The image's pixels and metadata as the format stores them; `path` names it in errors.
StatusOr<ImageBuffer> displacement_buffer(const std::string& path, const DisplacementImage& image,
                                          Format format) {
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
  ImageBuffer buffer;
  if (format == Format::kPng) {
    buffer = ImageBuffer::make(image.width, image.height, 1, PixelType::kUint16);
    std::memcpy(buffer.data.data(), codes.data(), buffer.data.size());
  } else {
    buffer = ImageBuffer::make(image.width, image.height, 1, PixelType::kFloat);
    std::memcpy(buffer.data.data(), image.d_m.data(), buffer.data.size());
    buffer.attributes["compression"] = "zip";
  }
  buffer.attributes["scanrig:offset_m"] = number(q.offset_m);
  buffer.attributes["scanrig:scale_m"] = number(q.scale_m);
  buffer.attributes["scanrig:quantisation_error_m"] = number(q.quantisation_error_m);
  buffer.attributes["ImageDescription"] =
      "scanrig displacement: offset_m=" + number(q.offset_m) + "; scale_m=" + number(q.scale_m) +
      "; quantisation_error_m=" + number(q.quantisation_error_m);
  return buffer;
}

Status write_impl(const std::string& path, const DisplacementImage& image) {
  SCANRIG_ASSIGN_OR_RETURN(const ImageBuffer buffer,
                           displacement_buffer(path, image, format_of(path)));
  SCANRIG_RETURN_IF_ERROR(annotate(write_image_file(path, buffer), "displacement image " + path));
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
  const bool exr = format == Format::kExr;
  ImageReadLimits limits;
  limits.max_channels = 1;
  SCANRIG_ASSIGN_OR_RETURN(
      const ImageBuffer buffer,
      read_image_file(path, exr ? PixelType::kFloat : PixelType::kUint16, limits));
  DisplacementImage image;
  image.width = buffer.width;
  image.height = buffer.height;
  auto attribute = [&](const std::string& key) -> std::string {
    const auto it = buffer.attributes.find(key);
    return it == buffer.attributes.end() ? std::string() : it->second;
  };
  const std::string desc = attribute("ImageDescription");
  auto meta = [&](const std::string& key) -> std::optional<double> {
    if (auto v = parse_number(attribute("scanrig:" + key))) return v;
    return from_description(desc, key);
  };
  const size_t n = static_cast<size_t>(image.width) * image.height;
  if (exr) {
    image.d_m.resize(n);
    std::memcpy(image.d_m.data(), buffer.data.data(), n * sizeof(float));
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
    std::memcpy(codes.data(), buffer.data.data(), n * sizeof(uint16_t));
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
  return image;
}

}  // namespace

// The image plug-in never throws; the try blocks keep a stray std exception (bad_alloc on a
// huge image) from crossing our module boundary.
Status write_displacement_image(const std::string& path, const DisplacementImage& image) {
  try {
    return write_impl(path, image);
  } catch (const std::exception& e) {
    return absl::InternalError("displacement image " + path + ": " + e.what());
  }
}

StatusOr<std::vector<uint8_t>> encode_displacement_png(const DisplacementImage& image) {
  try {
    SCANRIG_ASSIGN_OR_RETURN(const ImageBuffer buffer,
                             displacement_buffer("(in memory)", image, Format::kPng));
    StatusOr<std::vector<uint8_t>> bytes = encode_image(".png", buffer);
    if (!bytes.ok()) return annotate(bytes.status(), "displacement image");
    return bytes;
  } catch (const std::exception& e) {
    return absl::InternalError(std::string("displacement image (in memory): ") + e.what());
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

Status write_vector_displacement_image(const std::string& path,
                                       const VectorDisplacementImage& image) {
  if (format_of(path) != Format::kExr) {
    return absl::InvalidArgumentError("vector displacement image " + path +
                                      ": unsupported extension (use .exr)");
  }
  if (image.empty() || image.tbn_m.size() != 3 * static_cast<size_t>(image.width) * image.height) {
    return absl::InvalidArgumentError("vector displacement image " + path +
                                      ": empty or inconsistent size");
  }
  ImageBuffer buffer = ImageBuffer::make(image.width, image.height, 3, PixelType::kFloat);
  std::memcpy(buffer.data.data(), image.tbn_m.data(), buffer.data.size());
  buffer.attributes["compression"] = "zip";
  buffer.attributes["scanrig:channels"] =
      "R: along the control frame's tangent t, G: along its bitangent b, B: d along the "
      "interpolated normal nc (metres)";
  buffer.attributes["ImageDescription"] = "scanrig vector displacement";
  return write_image_file(path, buffer);
}

}  // namespace scanrig
