#include "event_file_reader.h"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <iterator>

namespace navidrive::driver::testing {

namespace fs = std::filesystem;

uint32_t TestMaskedCrc32c(std::string_view data) {
  uint32_t crc = 0xFFFFFFFFu;
  for (unsigned char c : data) {
    crc ^= c;
    for (int b = 0; b < 8; ++b) crc = (crc >> 1) ^ (0x82F63B78u & (0u - (crc & 1u)));
  }
  crc ^= 0xFFFFFFFFu;
  return ((crc >> 15) | (crc << 17)) + 0xa282ead8u;
}

std::vector<ReadScalar> ReadEventFile(const fs::path& path, std::string* file_version) {
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto u32 = [&](size_t at) {
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(static_cast<unsigned char>(bytes[at + i])) << (8 * i);
    return v;
  };
  auto varint = [](std::string_view b, size_t* at) {
    uint64_t v = 0;
    for (int shift = 0;; shift += 7) {
      const auto c = static_cast<unsigned char>(b[(*at)++]);
      v |= static_cast<uint64_t>(c & 0x7f) << shift;
      if (!(c & 0x80)) return v;
    }
  };
  // fields of one message: number -> (wire type, payload or fixed bits / varint in `num`)
  struct Field {
    int number, wire;
    std::string_view bytes;
    uint64_t num = 0;
  };
  auto fields = [&](std::string_view m) {
    std::vector<Field> out;
    for (size_t at = 0; at < m.size();) {
      const uint64_t key = varint(m, &at);
      Field f{static_cast<int>(key >> 3), static_cast<int>(key & 7), {}};
      if (f.wire == 0) {
        f.num = varint(m, &at);
      } else if (f.wire == 1 || f.wire == 5) {
        const int n = f.wire == 1 ? 8 : 4;
        for (int i = 0; i < n; ++i) f.num |= static_cast<uint64_t>(static_cast<unsigned char>(m[at + i])) << (8 * i);
        at += n;
      } else {
        const uint64_t len = varint(m, &at);
        f.bytes = m.substr(at, len);
        at += len;
      }
      out.push_back(f);
    }
    return out;
  };
  std::vector<ReadScalar> out;
  for (size_t at = 0; at < bytes.size();) {
    EXPECT_LE(at + 12, bytes.size());
    const std::string_view len_bytes(bytes.data() + at, 8);
    uint64_t len = 0;
    for (int i = 0; i < 8; ++i) len |= static_cast<uint64_t>(static_cast<unsigned char>(bytes[at + i])) << (8 * i);
    EXPECT_EQ(u32(at + 8), TestMaskedCrc32c(len_bytes)) << "length CRC at byte " << at;
    const std::string_view data(bytes.data() + at + 12, len);
    EXPECT_EQ(u32(at + 12 + len), TestMaskedCrc32c(data)) << "data CRC at byte " << at;
    at += 12 + len + 4;
    ReadScalar r;
    bool scalar = false;
    for (const Field& f : fields(data)) {
      if (f.number == 2 && f.wire == 0) r.step = static_cast<int64_t>(f.num);
      if (f.number == 3 && f.wire == 2) *file_version = std::string(f.bytes);
      if (f.number != 5 || f.wire != 2) continue;
      for (const Field& v : fields(f.bytes)) {  // Summary.value
        for (const Field& x : fields(v.bytes)) {
          if (x.number == 1) r.tag = std::string(x.bytes);
          if (x.number == 2 && x.wire == 5) {
            const auto bits = static_cast<uint32_t>(x.num);
            std::memcpy(&r.value, &bits, 4);
            scalar = true;
          }
        }
      }
    }
    if (scalar) out.push_back(r);
  }
  return out;
}

}  // namespace navidrive::driver::testing
