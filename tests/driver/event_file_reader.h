// A TensorBoard event file read back apart from the writer (tfevents.h): TFRecord framing (both
// masked CRC-32C checked with a bit-at-a-time CRC-32C of the test's own, reflected polynomial
// 0x82F63B78) and the Event / Summary / Value protobuf fields decoded by hand.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace navidrive::driver::testing {

uint32_t TestMaskedCrc32c(std::string_view data);

struct ReadScalar {
  std::string tag;
  int64_t step = 0;
  float value = 0;
};
std::vector<ReadScalar> ReadEventFile(const std::filesystem::path& path, std::string* file_version);

}  // namespace navidrive::driver::testing
