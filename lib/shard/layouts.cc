#include "shard/layouts.h"

#include <cstring>
#include <limits>

#include "shard/format.h"

namespace navidrive::shard::internal {
namespace {

using format::InRange;
using format::LoadI32;
using format::LoadI64;

// What int32 offsets can address: the presented types keep Arrow's plain 32-bit layout.
constexpr int64_t kMaxOffset = std::numeric_limits<int32_t>::max();

void StoreI32(std::vector<uint8_t>* buffer, int64_t i, int64_t v) {
  const auto n = static_cast<int32_t>(v);
  std::memcpy(buffer->data() + 4 * i, &n, 4);
}

// A view string longer than this is stored in a data buffer, shorter ones inline.
constexpr int32_t kInlineMax = 12;

struct ViewRef {
  int32_t length;
  const uint8_t* bytes;
};

ViewRef LoadView(const uint8_t* view, const std::vector<BufferView>& buffers) {
  const int32_t length = LoadI32(view);
  if (length <= kInlineMax) return {length, view + 4};
  return {length, buffers[static_cast<size_t>(LoadI32(view + 8))].data + LoadI32(view + 12)};
}

Status CheckView(const uint8_t* view, int64_t row, const std::vector<BufferView>& buffers, bool check_prefix) {
  const int32_t length = LoadI32(view);
  if (length < 0) return Status::InvalidData("row {}: view length {} is negative", row, length);
  if (length <= kInlineMax) return Status::Ok();
  const int32_t buffer = LoadI32(view + 8);
  const int32_t offset = LoadI32(view + 12);
  if (buffer < 0 || static_cast<size_t>(buffer) >= buffers.size()) {
    return Status::InvalidData("row {}: view names data buffer {}, the batch has {}", row, buffer, buffers.size());
  }
  const BufferView& b = buffers[static_cast<size_t>(buffer)];
  if (!InRange(offset, length, b.size)) {
    return Status::InvalidData("row {}: view [{}, +{}) lies outside the {}-byte data buffer {}", row, offset, length,
                               b.size, buffer);
  }
  if (check_prefix && std::memcmp(view + 4, b.data + offset, 4) != 0) {
    return Status::InvalidData("row {}: view prefix differs from the first bytes of its string", row);
  }
  return Status::Ok();
}

Status TooLong(int64_t row) {
  return Status::InvalidData("row {}: the column's values pass 2^31 - 1 bytes, the most navidrive reads into one batch",
                             row);
}

// Index `i` of a dictionary-encoded column, as int64; unsigned 64-bit indices past int64 give -1.
int64_t LoadIndex(const uint8_t* indices, int64_t i, TypeId type) {
  switch (type) {
    case TypeId::kInt8: return static_cast<int8_t>(indices[i]);
    case TypeId::kUInt8: return indices[i];
    case TypeId::kInt16: {
      int16_t v;
      std::memcpy(&v, indices + 2 * i, 2);
      return v;
    }
    case TypeId::kUInt16: {
      uint16_t v;
      std::memcpy(&v, indices + 2 * i, 2);
      return v;
    }
    case TypeId::kInt32: return LoadI32(indices + 4 * i);
    case TypeId::kUInt32: return static_cast<uint32_t>(LoadI32(indices + 4 * i));
    case TypeId::kInt64: return LoadI64(indices + 8 * i);
    case TypeId::kUInt64: {
      const auto v = static_cast<uint64_t>(LoadI64(indices + 8 * i));
      return v > static_cast<uint64_t>(std::numeric_limits<int64_t>::max()) ? -1 : static_cast<int64_t>(v);
    }
    default: return -1;
  }
}

// A validity bitmap of `length` rows: a copy of `source` (all valid when it has none) with the
// rows of `cleared` unset.
std::vector<uint8_t> ValidityWithout(const ArrayData& source, const std::vector<int64_t>& cleared) {
  std::vector<uint8_t> bits(static_cast<size_t>((source.length + 7) / 8), 0xFF);
  if (source.validity.data != nullptr) std::memcpy(bits.data(), source.validity.data, bits.size());
  for (int64_t row : cleared) bits[static_cast<size_t>(row >> 3)] &= static_cast<uint8_t>(~(1u << (row & 7)));
  return bits;
}

}  // namespace

Status NarrowOffsets(const BufferView& offsets, int64_t length, std::vector<uint8_t>* out) {
  out->assign(static_cast<size_t>(4 * (length + 1)), 0);
  if (length == 0 && offsets.size < 8) return Status::Ok();
  int64_t previous = 0;
  for (int64_t i = 0; i <= length; ++i) {
    const int64_t o = LoadI64(offsets.data + 8 * i);
    if (i == 0 && o < 0) return Status::InvalidData("first offset is negative ({})", o);
    if (i > 0 && o < previous) {
      return Status::InvalidData("row {}: offsets decrease ({} -> {})", i - 1, previous, o);
    }
    if (o > kMaxOffset) {
      return Status::InvalidData("row {}: 64-bit offset {} passes 2^31 - 1, the most navidrive reads", i > 0 ? i - 1 : 0,
                                 o);
    }
    StoreI32(out, i, o);
    previous = o;
  }
  return Status::Ok();
}

Status ViewsToPlain(const ArrayData& array, const BufferView& views, const std::vector<BufferView>& data_buffers,
                    bool check_prefix, PlainBuffers* out) {
  int64_t total = 0;
  for (int64_t i = 0; i < array.length; ++i) {
    if (array.IsNull(i)) continue;
    const uint8_t* view = views.data + 16 * i;
    NAVI_RETURN_IF_ERROR(CheckView(view, i, data_buffers, check_prefix));
    total += LoadI32(view);
    if (total > kMaxOffset) return TooLong(i);
  }
  out->offsets.assign(static_cast<size_t>(4 * (array.length + 1)), 0);
  out->data.resize(static_cast<size_t>(total));
  int64_t at = 0;
  for (int64_t i = 0; i < array.length; ++i) {
    if (array.IsValid(i)) {
      const ViewRef v = LoadView(views.data + 16 * i, data_buffers);
      if (v.length > 0) std::memcpy(out->data.data() + at, v.bytes, static_cast<size_t>(v.length));
      at += v.length;
    }
    StoreI32(&out->offsets, i + 1, at);
  }
  return Status::Ok();
}

Status ExpandDictionary(const ArrayData& array, const BufferView& indices, TypeId index_type, const Dictionary& dict,
                        int64_t dictionary_id, PlainBuffers* out) {
  int64_t total = 0;
  std::vector<int64_t> null_entries;  // valid rows whose dictionary entry is null
  for (int64_t i = 0; i < array.length; ++i) {
    if (array.IsNull(i)) continue;
    const int64_t k = LoadIndex(indices.data, i, index_type);
    if (k < 0 || k >= dict.size()) {
      return Status::InvalidData("row {}: dictionary index {} is out of range (dictionary {} has {} entries)", i,
                                 k < 0 && index_type == TypeId::kUInt64
                                     ? std::to_string(static_cast<uint64_t>(LoadI64(indices.data + 8 * i)))
                                     : std::to_string(k),
                                 dictionary_id, dict.size());
    }
    if (!dict.valid[static_cast<size_t>(k)]) {
      null_entries.push_back(i);
      continue;
    }
    total += dict.offsets[static_cast<size_t>(k) + 1] - dict.offsets[static_cast<size_t>(k)];
    if (total > kMaxOffset) return TooLong(i);
  }
  out->offsets.assign(static_cast<size_t>(4 * (array.length + 1)), 0);
  out->data.resize(static_cast<size_t>(total));
  int64_t at = 0;
  size_t next_null = 0;
  for (int64_t i = 0; i < array.length; ++i) {
    const bool entry_null = next_null < null_entries.size() && null_entries[next_null] == i;
    next_null += entry_null;
    if (array.IsValid(i) && !entry_null) {
      const auto k = static_cast<size_t>(LoadIndex(indices.data, i, index_type));
      const int64_t n = dict.offsets[k + 1] - dict.offsets[k];
      if (n > 0) std::memcpy(out->data.data() + at, dict.data.data() + dict.offsets[k], static_cast<size_t>(n));
      at += n;
    }
    StoreI32(&out->offsets, i + 1, at);
  }
  out->null_count = array.null_count + static_cast<int64_t>(null_entries.size());
  if (!null_entries.empty()) out->validity = ValidityWithout(array, null_entries);
  return Status::Ok();
}

Status AppendToDictionary(const ArrayData& values, Dictionary* dict) {
  NAVI_ASSIGN_OR_RETURN(const StringView v, AsString(values));
  for (int64_t i = 0; i < v.length; ++i) {
    const bool valid = v.IsValid(i);
    if (valid) dict->data.append(v[i]);
    dict->offsets.push_back(static_cast<int64_t>(dict->data.size()));
    dict->valid.push_back(valid ? 1 : 0);
  }
  return Status::Ok();
}

}  // namespace navidrive::shard::internal
