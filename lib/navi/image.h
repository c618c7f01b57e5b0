// Camera images for the prompt: decoded, resized (longest side <= max_side, INTER_AREA) and
// re-encoded as JPEG with OpenCV, then base64 data URIs for the chat API.
#pragma once

#include <cstdint>
#include <string>

#include "util/status.h"

namespace navidrive::navi {

struct ImageEncodeOptions {
  int max_side = 768;
  int jpeg_quality = 85;
  int64_t max_file_bytes = 64ll << 20;  // refuse larger source files (a corrupt or wrong file)
  Status Check() const;
};

struct EncodedImage {
  std::string jpeg;  // bytes
  int width = 0, height = 0;
  int source_width = 0, source_height = 0;
};

Result<EncodedImage> EncodeImageFile(const std::string& path, const ImageEncodeOptions& options);

std::string Base64Encode(std::string_view bytes);
std::string JpegDataUri(std::string_view jpeg);

// Identifies the encoder (OpenCV version), for cache keys: a different encoder is other bytes.
std::string ImageEncoderId();

}  // namespace navidrive::navi
