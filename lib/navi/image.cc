#include "navi/image.h"

#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/core/version.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "util/file.h"

namespace navidrive::navi {

Status ImageEncodeOptions::Check() const {
  if (max_side < 16 || max_side > 8192) return Status::InvalidArgument("--image-max-side {}: expected 16..8192", max_side);
  if (jpeg_quality < 1 || jpeg_quality > 100) {
    return Status::InvalidArgument("--jpeg-quality {}: expected 1..100", jpeg_quality);
  }
  if (max_file_bytes < 1) return Status::InvalidArgument("--max-image-bytes {}: expected >= 1", max_file_bytes);
  return Status::Ok();
}

std::string ImageEncoderId() { return "opencv-" CV_VERSION "-jpeg"; }

Result<EncodedImage> EncodeImageFile(const std::string& path, const ImageEncodeOptions& o) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) return Status::NotFound("image {}: no such file", path);
  if (st.st_size > o.max_file_bytes) {
    return Status::InvalidData("image {}: {} bytes, more than the {} byte limit", path, static_cast<int64_t>(st.st_size),
                               o.max_file_bytes);
  }
  NAVI_ASSIGN_OR_RETURN(const std::string bytes, ReadFileToString(path));
  cv::Mat img;
  try {
    const cv::Mat raw(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data()));
    img = cv::imdecode(raw, cv::IMREAD_COLOR);
  } catch (const cv::Exception& e) {
    return Status::InvalidData("image {}: cannot decode: {}", path, e.what());
  }
  if (img.empty()) return Status::InvalidData("image {}: cannot decode (not an image OpenCV reads)", path);
  EncodedImage out;
  out.source_width = img.cols;
  out.source_height = img.rows;
  const int side = std::max(img.cols, img.rows);
  cv::Mat resized = img;
  if (side > o.max_side) {
    const double s = static_cast<double>(o.max_side) / side;
    const int w = std::max(1, static_cast<int>(std::lround(img.cols * s)));
    const int h = std::max(1, static_cast<int>(std::lround(img.rows * s)));
    cv::resize(img, resized, cv::Size(w, h), 0, 0, cv::INTER_AREA);
  }
  out.width = resized.cols;
  out.height = resized.rows;
  std::vector<uchar> buf;
  try {
    if (!cv::imencode(".jpg", resized, buf, {cv::IMWRITE_JPEG_QUALITY, o.jpeg_quality})) {
      return Status::Internal("image {}: JPEG encoding failed", path);
    }
  } catch (const cv::Exception& e) {
    return Status::Internal("image {}: JPEG encoding failed: {}", path, e.what());
  }
  out.jpeg.assign(reinterpret_cast<const char*>(buf.data()), buf.size());
  return out;
}

std::string Base64Encode(std::string_view in) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  size_t i = 0;
  const auto* p = reinterpret_cast<const unsigned char*>(in.data());
  for (; i + 3 <= in.size(); i += 3) {
    const uint32_t v = (p[i] << 16) | (p[i + 1] << 8) | p[i + 2];
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (i + 1 == in.size()) {
    const uint32_t v = p[i] << 16;
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == in.size()) {
    const uint32_t v = (p[i] << 16) | (p[i + 1] << 8);
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

std::string JpegDataUri(std::string_view jpeg) { return "data:image/jpeg;base64," + Base64Encode(jpeg); }

}  // namespace navidrive::navi
