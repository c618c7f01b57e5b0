#include "shard/batch_decoder.h"

#include <algorithm>
#include <limits>

#include "shard/fb_schema.h"
#include "shard/format.h"
#include "simdjson.h"

namespace navidrive::shard::internal {
namespace fb = arrowfb;

namespace {

using format::InRange;
using format::LoadI32;
using format::LoadI64;

// Longer arrays than this (2^48 items) cannot come from a real file; bounding them keeps every
// size computation below far from int64 overflow.
constexpr int64_t kMaxLength = int64_t{1} << 48;

bool IsValidUtf8(const uint8_t* s, int64_t n) {
  return simdjson::validate_utf8(reinterpret_cast<const char*>(s), static_cast<size_t>(n));
}

// The first row of a utf8 array that is not valid UTF-8, or -1. One pass over the whole data
// buffer, then a look at each row start: a valid buffer cut only where no continuation byte
// (10xxxxxx) begins gives valid pieces. Rows under a null are skipped, byte by byte.
int64_t FirstInvalidUtf8Row(const ArrayData& a) {
  const auto* o = reinterpret_cast<const int32_t*>(a.values.data);
  if (a.length == 0) return -1;
  if (a.null_count == 0 && IsValidUtf8(a.data.data + o[0], o[a.length] - o[0])) {
    for (int64_t i = 1; i < a.length; ++i) {
      if (o[i] < o[a.length] && (a.data.data[o[i]] & 0xC0) == 0x80) return i;
    }
    return -1;
  }
  for (int64_t i = 0; i < a.length; ++i) {
    if (a.IsValid(i) && !IsValidUtf8(a.data.data + o[i], o[i + 1] - o[i])) return i;
  }
  return -1;
}

int64_t CountNulls(const uint8_t* bits, int64_t length) {
  int64_t valid = 0;
  const int64_t full = length / 8;
  for (int64_t i = 0; i < full; ++i) valid += __builtin_popcount(bits[i]);
  for (int64_t i = full * 8; i < length; ++i) valid += BitIsSet(bits, i);
  return length - valid;
}

// Bytes needed for `count` items of `width` bytes, saturating instead of overflowing.
int64_t Bytes(int64_t count, int64_t width) {
  return count > std::numeric_limits<int64_t>::max() / width ? std::numeric_limits<int64_t>::max() : count * width;
}

// How far into each of `num_buffers` data buffers the array's valid views reach: what the buffer
// must hold (it bounds decompression like `needed` does for other buffers).
std::vector<int64_t> ViewExtents(const ArrayData& a, const BufferView& views, int64_t num_buffers) {
  std::vector<int64_t> extent(static_cast<size_t>(num_buffers), 0);
  for (int64_t i = 0; i < a.length; ++i) {
    const uint8_t* v = views.data + 16 * i;
    const int64_t length = LoadI32(v);
    const int64_t buffer = LoadI32(v + 8);
    const int64_t offset = LoadI32(v + 12);
    if (a.IsNull(i) || length <= 12 || buffer < 0 || buffer >= num_buffers || offset < 0) continue;
    extent[static_cast<size_t>(buffer)] = std::max(extent[static_cast<size_t>(buffer)], offset + length);
  }
  return extent;
}

}  // namespace

Status BatchDecoder::ColumnError(const std::string& column, const Status& st) const {
  return Error("column '{}': {}", column, st.message());
}

Status BatchDecoder::CheckShape(const std::vector<Field>& fields, const std::vector<FieldLayout>& layouts) {
  BatchShape shape;
  for (size_t i = 0; i < fields.size(); ++i) CountNodesAndBuffers(fields[i], layouts[i], &shape);
  const int64_t have_nodes = src_.message->nodes() ? src_.message->nodes()->size() : 0;
  const int64_t have_buffers = src_.message->buffers() ? src_.message->buffers()->size() : 0;
  const auto* counts = src_.message->variadic_buffer_counts();
  const int64_t have_counts = counts ? counts->size() : 0;
  if (have_counts != shape.view_fields) {
    return Error("has {} variadic buffer counts, the schema has {} columns stored as views", have_counts,
                 shape.view_fields);
  }
  int64_t want_buffers = shape.buffers;
  for (int64_t i = 0; i < have_counts; ++i) {
    const auto n = LoadElement<int64_t>(counts, i);
    if (n < 0 || n > have_buffers) return Error("variadic buffer count {} of view column {} is invalid", n, i);
    want_buffers += n;
  }
  if (have_nodes != shape.nodes || have_buffers != want_buffers) {
    return Error("has {} field nodes and {} buffers, the schema needs {} and {}", have_nodes, have_buffers,
                 shape.nodes, want_buffers);
  }
  // Arrays point into `owned`'s inner vectors, whose memory stays put when the outer one grows.
  out_->owned.reserve(static_cast<size_t>(want_buffers));
  return Status::Ok();
}

Status BatchDecoder::Decode(const std::vector<Field>& fields, const std::vector<FieldLayout>& layouts) {
  NAVI_RETURN_IF_ERROR(CheckShape(fields, layouts));
  for (size_t i = 0; i < fields.size(); ++i) {
    const Field& f = fields[i];
    ArrayData a;
    NAVI_RETURN_IF_ERROR(DecodeArray(f, layouts[i], f.name, &a));
    if (a.length != out_->num_rows) {
      return Error("column '{}' has {} rows, the batch has {}", f.name, a.length, out_->num_rows);
    }
    out_->columns.push_back(std::move(a));
  }
  return Status::Ok();
}

BufferView BatchDecoder::Own(std::vector<uint8_t> bytes) {
  out_->owned.push_back(std::move(bytes));
  const std::vector<uint8_t>& b = out_->owned.back();
  return {b.empty() ? nullptr : b.data(), static_cast<int64_t>(b.size())};
}

// `needed` is how many bytes the array layout requires of this buffer (what the checks after
// decoding insist on); it bounds decompression when a writer did not declare the size.
Status BatchDecoder::NextBuffer(const std::string& column, const char* what, int64_t needed, BufferView* out,
                                bool prefix_only) {
  const auto b = LoadElement<fb::Buffer>(src_.message->buffers(), buffer_index_++);
  if (!InRange(b.offset(), b.length(), src_.body_length)) {
    return Error("column '{}': {} buffer [{}, +{}) lies outside the {}-byte body", column, what, b.offset(),
                 b.length(), src_.body_length);
  }
  const uint8_t* p = src_.body + b.offset();
  int64_t n = b.length();
  if (src_.compression != Compression::kNone && n > 0) {
    if (n < 8) return Error("column '{}': compressed {} buffer of {} bytes has no length prefix", column, what, n);
    if (LoadI64(p) != -1) return Decompress(column, what, p, n, needed, prefix_only, out);
    p += 8;
    n -= 8;
  }
  if (reinterpret_cast<uintptr_t>(p) % 8 != 0 && n > 0) {
    // The format requires 8-byte alignment; other writers' files should never need this copy.
    *out = Own(std::vector<uint8_t>(p, p + n));
    return Status::Ok();
  }
  *out = {n > 0 ? p : nullptr, n};
  return Status::Ok();
}

Status BatchDecoder::Decompress(const std::string& column, const char* what, const uint8_t* p, int64_t n,
                                int64_t needed, bool prefix_only, BufferView* out) {
  const int64_t uncompressed = LoadI64(p);
  p += 8;
  n -= 8;
  std::vector<uint8_t> decoded;
  Status st;
  if (uncompressed == n && prefix_only) {
    // As below; a view data buffer may hold more than its views reach (a sliced array's whole
    // buffer), and nothing past that is read.
    st = DecompressFramePrefix(src_.compression, p, n, needed, &decoded);
  } else if (uncompressed == n) {
    // apache-arrow JS (through 21.x) writes the compressed length here instead of the
    // uncompressed one; take what the frame holds, up to what the layout can use.
    constexpr int64_t kSlack = 64;  // writers may compress their padding too
    const int64_t cap = needed > std::numeric_limits<int64_t>::max() - 2 * kSlack
                            ? needed
                            : (needed + kSlack - 1) / kSlack * kSlack + kSlack;
    st = DecompressFrameBounded(src_.compression, p, n, cap, &decoded);
  } else {
    st = DecompressFrame(src_.compression, p, n, uncompressed, &decoded);
  }
  if (!st.ok()) return Error("column '{}': {} buffer: {}", column, what, st.message());
  *out = Own(std::move(decoded));
  return Status::Ok();
}

// Offsets start at >= 0 and never decrease; `last` gets the final one (0 for no rows).
Status BatchDecoder::CheckOffsets(const std::string& column, const BufferView& offsets, int64_t length,
                                  int64_t* last) {
  *last = 0;
  if (length == 0) {
    if (offsets.size >= 4) *last = LoadI32(offsets.data);
    if (*last < 0) return Error("column '{}': offset {} is negative", column, *last);
    return Status::Ok();
  }
  if (offsets.size / 4 < length + 1) {
    return Error("column '{}': offsets buffer holds {} bytes, {} rows need {}", column, offsets.size, length,
                 (length + 1) * 4);
  }
  const auto* o = reinterpret_cast<const int32_t*>(offsets.data);
  if (o[0] < 0) return Error("column '{}': first offset is negative ({})", column, o[0]);
  for (int64_t i = 0; i < length; ++i) {
    if (o[i + 1] < o[i]) return Error("column '{}': offsets decrease at row {} ({} -> {})", column, i, o[i], o[i + 1]);
  }
  *last = o[length];
  return Status::Ok();
}

// The offsets buffer of a utf8, binary or list array, as int32 offsets whatever the file holds.
Status BatchDecoder::NextOffsets(const std::string& column, Layout layout, int64_t length, BufferView* offsets,
                                 int64_t* last) {
  const int width = layout == Layout::kLarge ? 8 : 4;
  NAVI_RETURN_IF_ERROR(NextBuffer(column, "offsets", length > 0 ? Bytes(length + 1, width) : 0, offsets));
  if (layout == Layout::kLarge) {
    if (length > 0 && offsets->size / 8 < length + 1) {
      return Error("column '{}': 64-bit offsets buffer holds {} bytes, {} rows need {}", column, offsets->size,
                   length, (length + 1) * 8);
    }
    std::vector<uint8_t> narrow;
    if (Status st = NarrowOffsets(*offsets, length, &narrow); !st.ok()) return ColumnError(column, st);
    *offsets = Own(std::move(narrow));
  }
  return CheckOffsets(column, *offsets, length, last);
}

Status BatchDecoder::DecodeValidity(const std::string& column, ArrayData* a) {
  NAVI_RETURN_IF_ERROR(NextBuffer(column, "validity", (a->length + 7) / 8, &a->validity));
  if (a->null_count == 0) {
    a->validity = {};
  } else if (a->validity.size < (a->length + 7) / 8) {
    return Error("column '{}': validity bitmap holds {} bytes, {} rows need {}", column, a->validity.size, a->length,
                 (a->length + 7) / 8);
  } else if (options_.full_validation && CountNulls(a->validity.data, a->length) != a->null_count) {
    return Error("column '{}': null count {} does not match its validity bitmap ({})", column, a->null_count,
                 CountNulls(a->validity.data, a->length));
  }
  return Status::Ok();
}

Status BatchDecoder::CheckUtf8(const std::string& column, const ArrayData& a) const {
  if (a.type().id != TypeId::kUtf8 || !check_utf8_) return Status::Ok();
  if (const int64_t row = FirstInvalidUtf8Row(a); row >= 0) {
    return Error("column '{}': row {} is not valid UTF-8", column, row);
  }
  return Status::Ok();
}

Status BatchDecoder::DecodeArray(const Field& field, const FieldLayout& layout, const std::string& column,
                                 ArrayData* a) {
  if (++depth_ > kMaxNestingDepth) return Error("column '{}' nests too deeply", column);
  const auto node = LoadElement<fb::FieldNode>(src_.message->nodes(), node_index_++);
  a->field = &field;
  a->length = node.length();
  a->null_count = node.null_count();
  if (a->length < 0 || a->length > kMaxLength || a->null_count < 0 || a->null_count > a->length) {
    return Error("column '{}': invalid length {} / null count {}", column, a->length, a->null_count);
  }
  NAVI_RETURN_IF_ERROR(DecodeValidity(column, a));
  if (layout.dictionary) {
    NAVI_RETURN_IF_ERROR(DecodeDictionary(layout, column, a));
    --depth_;
    return Status::Ok();
  }
  switch (field.type.id) {
    case TypeId::kUtf8:
    case TypeId::kBinary: NAVI_RETURN_IF_ERROR(DecodeBinary(layout, column, a)); break;
    case TypeId::kList: NAVI_RETURN_IF_ERROR(DecodeList(field, layout, column, a)); break;
    case TypeId::kFixedSizeList: NAVI_RETURN_IF_ERROR(DecodeFixedSizeList(field, layout, column, a)); break;
    case TypeId::kStruct: NAVI_RETURN_IF_ERROR(DecodeStruct(field, layout, column, a)); break;
    default: NAVI_RETURN_IF_ERROR(DecodePrimitive(field, column, a)); break;
  }
  --depth_;
  return Status::Ok();
}

Status BatchDecoder::DecodeBinary(const FieldLayout& layout, const std::string& column, ArrayData* a) {
  if (layout.layout == Layout::kView) return DecodeViews(column, a);
  int64_t last = 0;
  NAVI_RETURN_IF_ERROR(NextOffsets(column, layout.layout, a->length, &a->values, &last));
  NAVI_RETURN_IF_ERROR(NextBuffer(column, "data", last, &a->data));
  if (last > a->data.size) {
    return Error("column '{}': last offset {} passes the end of the {}-byte data buffer", column, last, a->data.size);
  }
  return CheckUtf8(column, *a);
}

Status BatchDecoder::DecodeViews(const std::string& column, ArrayData* a) {
  BufferView views;
  NAVI_RETURN_IF_ERROR(NextBuffer(column, "views", Bytes(a->length, 16), &views));
  if (views.size / 16 < a->length) {
    return Error("column '{}': views buffer holds {} bytes, {} rows need {}", column, views.size, a->length,
                 Bytes(a->length, 16));
  }
  // CheckShape matched the counts to the view columns and the buffers.
  const auto num_data = LoadElement<int64_t>(src_.message->variadic_buffer_counts(), view_index_++);
  const std::vector<int64_t> extent = ViewExtents(*a, views, num_data);
  std::vector<BufferView> data(static_cast<size_t>(num_data));
  for (size_t i = 0; i < data.size(); ++i) {
    NAVI_RETURN_IF_ERROR(NextBuffer(column, "view data", extent[i], &data[i], /*prefix_only=*/true));
  }
  PlainBuffers plain;
  if (Status st = ViewsToPlain(*a, views, data, options_.full_validation, &plain); !st.ok()) {
    return ColumnError(column, st);
  }
  a->values = Own(std::move(plain.offsets));
  a->data = Own(std::move(plain.data));
  return CheckUtf8(column, *a);
}

Status BatchDecoder::DecodeDictionary(const FieldLayout& layout, const std::string& column, ArrayData* a) {
  const int width = DataType{layout.index_type, 0, {}}.byte_width();
  BufferView indices;
  NAVI_RETURN_IF_ERROR(NextBuffer(column, "dictionary indices", Bytes(a->length, width), &indices));
  if (indices.size / width < a->length) {
    return Error("column '{}': dictionary indices buffer holds {} bytes, {} rows need {}", column, indices.size,
                 a->length, Bytes(a->length, width));
  }
  const auto it = dictionaries_.find(layout.dictionary_id);
  if (it == dictionaries_.end() && a->null_count < a->length) {
    return Error("column '{}': the file has no dictionary batch with id {}", column, layout.dictionary_id);
  }
  static const Dictionary kNone;
  PlainBuffers plain;
  if (Status st = ExpandDictionary(*a, indices, layout.index_type, it == dictionaries_.end() ? kNone : it->second,
                                   layout.dictionary_id, &plain);
      !st.ok()) {
    return ColumnError(column, st);
  }
  a->values = Own(std::move(plain.offsets));
  a->data = Own(std::move(plain.data));
  if (!plain.validity.empty()) {
    a->validity = Own(std::move(plain.validity));
    a->null_count = plain.null_count;
  }
  return CheckUtf8(column, *a);
}

Status BatchDecoder::DecodeList(const Field& field, const FieldLayout& layout, const std::string& column,
                                ArrayData* a) {
  int64_t last = 0;
  NAVI_RETURN_IF_ERROR(NextOffsets(column, layout.layout, a->length, &a->values, &last));
  a->children.emplace_back();
  NAVI_RETURN_IF_ERROR(DecodeArray(field.type.children[0], layout.children[0], column + ".item", &a->children[0]));
  if (last > a->children[0].length) {
    return Error("column '{}': last offset {} passes the end of the {}-item array", column, last,
                 a->children[0].length);
  }
  return Status::Ok();
}

Status BatchDecoder::DecodeFixedSizeList(const Field& field, const FieldLayout& layout, const std::string& column,
                                         ArrayData* a) {
  const DataType& t = field.type;
  a->children.emplace_back();
  NAVI_RETURN_IF_ERROR(DecodeArray(t.children[0], layout.children[0], column + ".item", &a->children[0]));
  if (t.list_size > 0 && a->children[0].length / t.list_size < a->length) {
    return Error("column '{}': {} rows of {} items need {} items, the item array has {}", column, a->length,
                 t.list_size, Bytes(a->length, t.list_size), a->children[0].length);
  }
  return Status::Ok();
}

Status BatchDecoder::DecodeStruct(const Field& field, const FieldLayout& layout, const std::string& column,
                                  ArrayData* a) {
  const DataType& t = field.type;
  a->children.resize(t.children.size());
  for (size_t i = 0; i < t.children.size(); ++i) {
    NAVI_RETURN_IF_ERROR(DecodeArray(t.children[i], layout.children[i], column + "." + t.children[i].name,
                                &a->children[i]));
    if (a->children[i].length < a->length) {
      return Error("column '{}': struct has {} rows, child '{}' has {}", column, a->length, t.children[i].name,
                   a->children[i].length);
    }
  }
  return Status::Ok();
}

Status BatchDecoder::DecodePrimitive(const Field& field, const std::string& column, ArrayData* a) {
  const DataType& t = field.type;
  if (t.id == TypeId::kBool) {
    NAVI_RETURN_IF_ERROR(NextBuffer(column, "values", (a->length + 7) / 8, &a->values));
    if (a->values.size < (a->length + 7) / 8) {
      return Error("column '{}': bool buffer holds {} bytes, {} rows need {}", column, a->values.size, a->length,
                   (a->length + 7) / 8);
    }
    return Status::Ok();
  }
  const int w = t.byte_width();
  NAVI_RETURN_IF_ERROR(NextBuffer(column, "values", Bytes(a->length, w), &a->values));
  if (a->values.size / w < a->length) {
    return Error("column '{}': {} buffer holds {} bytes, {} rows need {}", column, t.ToString(), a->values.size,
                 a->length, a->length * w);
  }
  return Status::Ok();
}

}  // namespace navidrive::shard::internal
