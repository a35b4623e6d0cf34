#pragma once
// The entry points of libscanrig_oiio_plugin.so. Host and plug-in are built together by
// the same compiler, so C++ types cross the boundary; extern "C" only fixes the symbol names
// that dlsym() looks up. No exception crosses it: failures return false with a message.
#include <cstdint>
#include <string>
#include <vector>

#include "imageio/image_file.h"

extern "C" {
using ScanrigOiioWriteFn = bool (*)(const char* path, const scanrig::ImageBuffer* image,
                                    std::string* error);
using ScanrigOiioEncodeFn = bool (*)(const char* extension, const scanrig::ImageBuffer* image,
                                     std::vector<uint8_t>* bytes, std::string* error);
using ScanrigOiioReadFn = bool (*)(const char* path, int pixel_type, int64_t max_texels,
                                   int max_channels, scanrig::ImageBuffer* out, std::string* error);
}

inline constexpr const char* kScanrigOiioWriteSymbol = "scanrig_oiio_write";
inline constexpr const char* kScanrigOiioEncodeSymbol = "scanrig_oiio_encode";
inline constexpr const char* kScanrigOiioReadSymbol = "scanrig_oiio_read";
