#include "driver/train/tfevents.h"

#include <charconv>
#include <cstring>
#include <filesystem>

#include <isa-l/crc.h>

#include <fmt/core.h>

#include "util/file.h"

namespace navidrive::driver {

namespace fs = std::filesystem;

uint32_t Crc32c(std::string_view data) {
  // ISA-L's iSCSI CRC is CRC-32C with the initial value and final XOR left to the caller.
  auto* p = reinterpret_cast<unsigned char*>(const_cast<char*>(data.data()));
  return crc32_iscsi(p, static_cast<int>(data.size()), 0xFFFFFFFFu) ^ 0xFFFFFFFFu;
}

uint32_t MaskedCrc32c(std::string_view data) {
  const uint32_t crc = Crc32c(data);
  return ((crc >> 15) | (crc << 17)) + 0xa282ead8u;
}

namespace {

void PutFixed32(std::string* out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

void PutFixed64(std::string* out, uint64_t v) {
  for (int i = 0; i < 8; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

void PutVarint(std::string* out, uint64_t v) {
  while (v >= 0x80) {
    out->push_back(static_cast<char>((v & 0x7f) | 0x80));
    v >>= 7;
  }
  out->push_back(static_cast<char>(v));
}

void PutDouble(std::string* out, int field, double v) {
  uint64_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  PutVarint(out, static_cast<uint64_t>(field) << 3 | 1);
  PutFixed64(out, bits);
}

void PutBytes(std::string* out, int field, std::string_view bytes) {
  PutVarint(out, static_cast<uint64_t>(field) << 3 | 2);
  PutVarint(out, bytes.size());
  out->append(bytes);
}

}  // namespace

std::string TfRecord(std::string_view data) {
  std::string len, out;
  PutFixed64(&len, data.size());
  out = len;
  PutFixed32(&out, MaskedCrc32c(len));
  out.append(data);
  PutFixed32(&out, MaskedCrc32c(data));
  return out;
}

std::string FileVersionEvent(double wall_time) {
  std::string e;
  PutDouble(&e, 1, wall_time);
  PutBytes(&e, 3, "brain.Event:2");
  return e;
}

std::string ScalarEvent(double wall_time, int64_t step, std::string_view tag, float value) {
  std::string v;
  PutBytes(&v, 1, tag);
  uint32_t bits;
  std::memcpy(&bits, &value, sizeof bits);
  PutVarint(&v, 2 << 3 | 5);
  PutFixed32(&v, bits);
  std::string summary;
  PutBytes(&summary, 1, v);
  std::string e;
  PutDouble(&e, 1, wall_time);
  PutVarint(&e, 2 << 3 | 0);
  PutVarint(&e, static_cast<uint64_t>(step));
  PutBytes(&e, 5, summary);
  return e;
}

Result<std::vector<CsvScalar>> ScalarsOfMetricsCsv(std::string_view csv) {
  std::vector<CsvScalar> out;
  int line_no = 0, row = 0;
  size_t pos = 0;
  while (pos < csv.size()) {
    size_t end = csv.find('\n', pos);
    if (end == std::string_view::npos) end = csv.size();
    const std::string_view line = csv.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (line.empty() || (line_no == 1 && line.substr(0, 6) == "epoch,")) continue;
    std::vector<std::string_view> f;
    for (size_t a = 0;;) {
      const size_t b = line.find(',', a);
      f.push_back(line.substr(a, b == std::string_view::npos ? std::string_view::npos : b - a));
      if (b == std::string_view::npos) break;
      a = b + 1;
    }
    auto bad = [&](std::string_view why) {
      return Status::InvalidData("metrics.csv line {}: {}: '{}'", line_no, why, line);
    };
    if (f.size() != 7) return bad(fmt::format("{} fields, expected 7", f.size()));
    int64_t step = 0;
    if (std::from_chars(f[1].data(), f[1].data() + f[1].size(), step).ec != std::errc() || step < 0) {
      return bad("step is not a non-negative integer");
    }
    auto add = [&](std::string_view field, const char* tag) -> Status {
      if (field.empty()) return Status::Ok();
      float v = 0;
      const auto r = std::from_chars(field.data(), field.data() + field.size(), v);
      if (r.ec != std::errc() || r.ptr != field.data() + field.size()) return bad(fmt::format("{} is not a number", tag));
      out.push_back({row, tag, step, v});
      return Status::Ok();
    };
    if (f[2] == "train") {
      NAVI_RETURN_IF_ERROR(add(f[4], "train/loss"));
      NAVI_RETURN_IF_ERROR(add(f[3], "train/lr"));
      NAVI_RETURN_IF_ERROR(add(f[6], "train/tokens_per_s"));
    } else if (f[2] == "val") {
      NAVI_RETURN_IF_ERROR(add(f[4], "val/loss"));
    } else {
      return bad("kind is neither train nor val");
    }
    ++row;
  }
  return out;
}

Status WriteEventFile(const std::string& dir, double start_time, std::string_view csv,
                      const std::vector<double>& row_wall_times) {
  NAVI_ASSIGN_OR_RETURN(const std::vector<CsvScalar> scalars, ScalarsOfMetricsCsv(csv));
  std::string file = TfRecord(FileVersionEvent(start_time));
  for (const CsvScalar& s : scalars) {
    const double wall = s.row < static_cast<int>(row_wall_times.size()) ? row_wall_times[s.row] : start_time;
    file += TfRecord(ScalarEvent(wall, s.step, s.tag, s.value));
  }
  const std::string name = fmt::format("events.out.tfevents.{}.driver-sft", static_cast<int64_t>(start_time));
  NAVI_RETURN_IF_ERROR(WriteFileAtomic((fs::path(dir) / name).string(), file));
  std::error_code ec;
  std::vector<fs::path> older;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string other = entry.path().filename().string();
    if (other != name && other.find("tfevents") != std::string::npos) older.push_back(entry.path());
  }
  for (const fs::path& p : older) fs::remove(p, ec);
  return Status::Ok();
}

}  // namespace navidrive::driver
