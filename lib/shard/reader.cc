#include "shard/reader.h"

#include <cstring>
#include <limits>

#include "File_generated.h"
#include "Message_generated.h"
#include "shard/fb_schema.h"
#include "shard/format.h"
#include "simdjson.h"

namespace navidrive::shard {
namespace fb = arrowfb;

namespace {

// Longer arrays than this (2^48 items) cannot come from a real file; bounding them keeps every
// size computation below far from int64 overflow.
constexpr int64_t kMaxLength = int64_t{1} << 48;

int32_t LoadI32(const uint8_t* p) {
  int32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

int64_t LoadI64(const uint8_t* p) {
  int64_t v;
  std::memcpy(&v, p, 8);
  return v;
}

// [offset, offset + length) lies inside [0, limit), without overflow.
bool InRange(int64_t offset, int64_t length, int64_t limit) {
  return offset >= 0 && length >= 0 && offset <= limit && length <= limit - offset;
}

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

// Decodes the arrays of one record batch, checking each node and buffer against the body.
class BatchDecoder {
 public:
  BatchDecoder(const std::string& path, int batch_index, const fb::RecordBatch* msg, const uint8_t* body,
               int64_t body_length, Compression compression, const ReaderOptions& options, RecordBatch* out)
      : path_(path),
        batch_index_(batch_index),
        msg_(msg),
        body_(body),
        body_length_(body_length),
        compression_(compression),
        options_(options),
        out_(out) {}

  Status Decode(const Schema& schema) {
    int64_t want_nodes = 0;
    int64_t want_buffers = 0;
    for (const Field& f : schema.fields) internal::CountNodesAndBuffers(f, &want_nodes, &want_buffers);
    const int64_t have_nodes = msg_->nodes() ? msg_->nodes()->size() : 0;
    const int64_t have_buffers = msg_->buffers() ? msg_->buffers()->size() : 0;
    if (have_nodes != want_nodes || have_buffers != want_buffers) {
      return Error("has {} field nodes and {} buffers, the schema needs {} and {}", have_nodes, have_buffers,
                   want_nodes, want_buffers);
    }
    // Buffers of compressed bodies may be decompressed before the batch is done; reserve so that
    // `owned` never reallocates while arrays point into it.
    out_->owned.reserve(static_cast<size_t>(want_buffers));
    for (const Field& f : schema.fields) {
      ArrayData a;
      RETURN_IF_ERROR(DecodeArray(f, f.name, &a));
      if (a.length != out_->num_rows) {
        return Error("column '{}' has {} rows, the batch has {}", f.name, a.length, out_->num_rows);
      }
      out_->columns.push_back(std::move(a));
    }
    return Status::Ok();
  }

 private:
  template <typename... Args>
  Status Error(fmt::format_string<Args...> f, Args&&... args) const {
    return Status::InvalidData("{}: record batch {}: {}", path_, batch_index_,
                               fmt::format(f, std::forward<Args>(args)...));
  }

  // `needed` is how many bytes the array layout requires of this buffer (what the checks after
  // decoding insist on); it bounds decompression when a writer did not declare the size.
  Status NextBuffer(const std::string& column, const char* what, int64_t needed, BufferView* out) {
    const fb::Buffer* b = msg_->buffers()->Get(static_cast<flatbuffers::uoffset_t>(buffer_index_++));
    if (!InRange(b->offset(), b->length(), body_length_)) {
      return Error("column '{}': {} buffer [{}, +{}) lies outside the {}-byte body", column, what, b->offset(),
                   b->length(), body_length_);
    }
    const uint8_t* p = body_ + b->offset();
    int64_t n = b->length();
    if (compression_ != Compression::kNone && n > 0) {
      if (n < 8) return Error("column '{}': compressed {} buffer of {} bytes has no length prefix", column, what, n);
      const int64_t uncompressed = LoadI64(p);
      p += 8;
      n -= 8;
      if (uncompressed != -1) {
        std::vector<uint8_t> decoded;
        Status st;
        if (uncompressed == n) {
          // apache-arrow JS (through 21.x) writes the compressed length here instead of the
          // uncompressed one; take what the frame holds, up to what the layout can use.
          constexpr int64_t kSlack = 64;  // writers may compress their padding too
          const int64_t cap = needed > std::numeric_limits<int64_t>::max() - 2 * kSlack
                                  ? needed
                                  : (needed + kSlack - 1) / kSlack * kSlack + kSlack;
          st = DecompressFrameBounded(compression_, p, n, cap, &decoded);
        } else {
          st = DecompressFrame(compression_, p, n, uncompressed, &decoded);
        }
        if (!st.ok()) return Error("column '{}': {} buffer: {}", column, what, st.message());
        out_->owned.push_back(std::move(decoded));
        *out = {out_->owned.back().empty() ? nullptr : out_->owned.back().data(),
                static_cast<int64_t>(out_->owned.back().size())};
        return Status::Ok();
      }
    }
    if (reinterpret_cast<uintptr_t>(p) % 8 != 0 && n > 0) {
      // The format requires 8-byte alignment; other writers' files should never need this copy.
      out_->owned.emplace_back(p, p + n);
      p = out_->owned.back().data();
    }
    *out = {n > 0 ? p : nullptr, n};
    return Status::Ok();
  }

  // Bytes needed for `count` items of `width` bytes, saturating instead of overflowing.
  static int64_t Bytes(int64_t count, int64_t width) {
    return count > std::numeric_limits<int64_t>::max() / width ? std::numeric_limits<int64_t>::max()
                                                                : count * width;
  }

  // Offsets start at >= 0 and never decrease; `last` gets the final one (0 for no rows).
  Status CheckOffsets(const std::string& column, const BufferView& offsets, int64_t length, int64_t* last) {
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

  Status DecodeArray(const Field& field, const std::string& column, ArrayData* a) {
    if (++depth_ > internal::kMaxNestingDepth) return Error("column '{}' nests too deeply", column);
    const fb::FieldNode* node = msg_->nodes()->Get(static_cast<flatbuffers::uoffset_t>(node_index_++));
    a->field = &field;
    a->length = node->length();
    a->null_count = node->null_count();
    if (a->length < 0 || a->length > kMaxLength || a->null_count < 0 || a->null_count > a->length) {
      return Error("column '{}': invalid length {} / null count {}", column, a->length, a->null_count);
    }
    RETURN_IF_ERROR(NextBuffer(column, "validity", (a->length + 7) / 8, &a->validity));
    if (a->null_count == 0) {
      a->validity = {};
    } else if (a->validity.size < (a->length + 7) / 8) {
      return Error("column '{}': validity bitmap holds {} bytes, {} rows need {}", column, a->validity.size,
                   a->length, (a->length + 7) / 8);
    } else if (options_.full_validation && CountNulls(a->validity.data, a->length) != a->null_count) {
      return Error("column '{}': null count {} does not match its validity bitmap ({})", column, a->null_count,
                   CountNulls(a->validity.data, a->length));
    }

    const DataType& t = field.type;
    switch (t.id) {
      case TypeId::kBool:
        RETURN_IF_ERROR(NextBuffer(column, "values", (a->length + 7) / 8, &a->values));
        if (a->values.size < (a->length + 7) / 8) {
          return Error("column '{}': bool buffer holds {} bytes, {} rows need {}", column, a->values.size, a->length,
                       (a->length + 7) / 8);
        }
        break;
      case TypeId::kUtf8:
      case TypeId::kBinary: {
        const int64_t offsets_needed = a->length > 0 ? Bytes(a->length + 1, 4) : 0;
        RETURN_IF_ERROR(NextBuffer(column, "offsets", offsets_needed, &a->values));
        int64_t last = 0;
        RETURN_IF_ERROR(CheckOffsets(column, a->values, a->length, &last));
        RETURN_IF_ERROR(NextBuffer(column, "data", last, &a->data));
        if (last > a->data.size) {
          return Error("column '{}': last offset {} passes the end of the {}-byte data buffer", column, last,
                       a->data.size);
        }
        if (t.id == TypeId::kUtf8 && (options_.full_validation || options_.check_utf8)) {
          if (const int64_t row = FirstInvalidUtf8Row(*a); row >= 0) {
            return Error("column '{}': row {} is not valid UTF-8", column, row);
          }
        }
        break;
      }
      case TypeId::kList: {
        RETURN_IF_ERROR(NextBuffer(column, "offsets", a->length > 0 ? Bytes(a->length + 1, 4) : 0, &a->values));
        int64_t last = 0;
        RETURN_IF_ERROR(CheckOffsets(column, a->values, a->length, &last));
        a->children.emplace_back();
        RETURN_IF_ERROR(DecodeArray(t.children[0], column + ".item", &a->children[0]));
        if (last > a->children[0].length) {
          return Error("column '{}': last offset {} passes the end of the {}-item array", column, last,
                       a->children[0].length);
        }
        break;
      }
      case TypeId::kFixedSizeList: {
        a->children.emplace_back();
        RETURN_IF_ERROR(DecodeArray(t.children[0], column + ".item", &a->children[0]));
        if (t.list_size > 0 && a->children[0].length / t.list_size < a->length) {
          return Error("column '{}': {} rows of {} items need {} items, the item array has {}", column, a->length,
                       t.list_size, Bytes(a->length, t.list_size), a->children[0].length);
        }
        break;
      }
      case TypeId::kStruct:
        a->children.resize(t.children.size());
        for (size_t i = 0; i < t.children.size(); ++i) {
          RETURN_IF_ERROR(DecodeArray(t.children[i], column + "." + t.children[i].name, &a->children[i]));
          if (a->children[i].length < a->length) {
            return Error("column '{}': struct has {} rows, child '{}' has {}", column, a->length,
                         t.children[i].name, a->children[i].length);
          }
        }
        break;
      default: {
        const int w = t.byte_width();
        RETURN_IF_ERROR(NextBuffer(column, "values", Bytes(a->length, w), &a->values));
        if (a->values.size / w < a->length) {
          return Error("column '{}': {} buffer holds {} bytes, {} rows need {}", column, t.ToString(), a->values.size,
                       a->length, a->length * w);
        }
        break;
      }
    }
    --depth_;
    return Status::Ok();
  }

  const std::string& path_;
  int batch_index_;
  const fb::RecordBatch* msg_;
  const uint8_t* body_;
  int64_t body_length_;
  Compression compression_;
  const ReaderOptions& options_;
  RecordBatch* out_;
  int64_t node_index_ = 0;
  int64_t buffer_index_ = 0;
  int depth_ = 0;
};

}  // namespace

ShardReader::~ShardReader() = default;

Result<std::unique_ptr<ShardReader>> ShardReader::Open(const std::string& path, ReaderOptions options) {
  std::unique_ptr<ShardReader> r(new ShardReader());
  r->path_ = path;
  r->options_ = options;
  ASSIGN_OR_RETURN(r->file_, MappedFile::Open(path));
  RETURN_IF_ERROR(r->Init());
  return r;
}

Result<int> ShardReader::ColumnIndex(std::string_view name) const {
  const int i = schema_.FieldIndex(name);
  if (i < 0) return Status::InvalidData("{}: no column named '{}'", path_, name);
  return i;
}

Status ShardReader::Init() {
  const uint8_t* data = file_->data();
  const int64_t size = file_->size();
  constexpr int64_t kMinSize = 8 + 4 + 6;  // magic + padding, footer length, magic
  if (size < kMinSize) {
    return Status::InvalidData("{}: {} bytes is too short for an Arrow IPC file (truncated?)", path_, size);
  }
  if (std::memcmp(data, format::kFileMagic, 6) != 0) {
    return Status::InvalidData("{}: not an Arrow IPC file (no ARROW1 magic at the start)", path_);
  }
  if (std::memcmp(data + size - 6, format::kFileMagic, 6) != 0) {
    return Status::InvalidData("{}: no ARROW1 magic at the end (truncated or still being written?)", path_);
  }
  const int64_t footer_length = LoadI32(data + size - 10);
  const int64_t footer_offset = size - 10 - footer_length;
  if (footer_length <= 0 || footer_offset < 8) {
    return Status::InvalidData("{}: footer length {} does not fit the {}-byte file", path_, footer_length, size);
  }

  // Flatbuffer accessors load scalars in place, so a flatbuffer must sit 8-byte aligned.
  auto aligned = [&](const uint8_t* p, int64_t n) -> const uint8_t* {
    if (reinterpret_cast<uintptr_t>(p) % 8 == 0) return p;
    aligned_copies_.emplace_back(static_cast<size_t>((n + 7) / 8));
    std::memcpy(aligned_copies_.back().data(), p, static_cast<size_t>(n));
    return reinterpret_cast<const uint8_t*>(aligned_copies_.back().data());
  };

  const uint8_t* footer_bytes = aligned(data + footer_offset, footer_length);
  flatbuffers::Verifier footer_verifier(footer_bytes, static_cast<size_t>(footer_length), 64, 1000000);
  if (!fb::VerifyFooterBuffer(footer_verifier)) {
    return Status::InvalidData("{}: footer at offset {} is corrupt (flatbuffer verification failed)", path_,
                               footer_offset);
  }
  const fb::Footer* footer = fb::GetFooter(footer_bytes);
  ASSIGN_OR_RETURN(schema_, internal::ParseSchema(footer->schema(), path_));
  if (footer->dictionaries() && footer->dictionaries()->size() > 0) {
    return Status::Unimplemented("{}: dictionary batches are not supported", path_);
  }

  const auto* blocks = footer->record_batches();
  const size_t num_blocks = blocks ? blocks->size() : 0;
  batches_.reserve(num_blocks);
  for (size_t i = 0; i < num_blocks; ++i) {
    const fb::Block* b = blocks->Get(static_cast<flatbuffers::uoffset_t>(i));
    const int64_t offset = b->offset();
    const int64_t meta_length = b->meta_data_length();
    const int64_t body_length = b->body_length();
    if (meta_length < 8 || !InRange(offset, meta_length, footer_offset) ||
        !InRange(offset + meta_length, body_length, footer_offset)) {
      return Status::InvalidData("{}: record batch {} block (offset {}, metadata {}, body {}) lies outside the data "
                                 "region [8, {})",
                                 path_, i, offset, meta_length, body_length, footer_offset);
    }
    const uint8_t* msg_start = data + offset;
    int64_t prefix = 4;
    int64_t fb_length = LoadI32(msg_start);
    if (static_cast<uint32_t>(fb_length) == format::kContinuation) {
      prefix = 8;
      fb_length = LoadI32(msg_start + 4);
    }
    if (fb_length <= 0 || fb_length > meta_length - prefix) {
      return Status::InvalidData("{}: record batch {}: message length {} does not fit its {}-byte metadata block",
                                 path_, i, fb_length, meta_length);
    }
    const uint8_t* fb_bytes = aligned(msg_start + prefix, fb_length);
    flatbuffers::Verifier verifier(fb_bytes, static_cast<size_t>(fb_length), 64, 1000000);
    if (!fb::VerifyMessageBuffer(verifier)) {
      return Status::InvalidData("{}: record batch {}: message at offset {} is corrupt (flatbuffer verification "
                                 "failed)",
                                 path_, i, offset);
    }
    const fb::Message* msg = fb::GetMessage(fb_bytes);
    const fb::RecordBatch* rb = msg->header_as_RecordBatch();
    if (rb == nullptr) {
      return Status::InvalidData("{}: record batch {}: message is a {}, not a record batch", path_, i,
                                 fb::EnumNameMessageHeader(msg->header_type()));
    }
    if (msg->body_length() < 0 || msg->body_length() > body_length) {
      return Status::InvalidData("{}: record batch {}: message body of {} bytes exceeds the block's {}", path_, i,
                                 msg->body_length(), body_length);
    }
    if (rb->length() < 0 || rb->length() > kMaxLength) {
      return Status::InvalidData("{}: record batch {}: invalid row count {}", path_, i, rb->length());
    }
    Compression c = Compression::kNone;
    if (const fb::BodyCompression* bc = rb->compression()) {
      if (bc->method() != fb::BodyCompressionMethod::BUFFER) {
        return Status::Unimplemented("{}: record batch {}: unknown body compression method", path_, i);
      }
      if (bc->codec() == fb::CompressionType::ZSTD) {
        c = Compression::kZstd;
      } else if (bc->codec() == fb::CompressionType::LZ4_FRAME) {
        c = Compression::kLz4Frame;
      } else {
        return Status::Unimplemented("{}: record batch {}: unknown compression codec {}", path_, i,
                                     static_cast<int>(bc->codec()));
      }
    }
    if (i == 0) compression_ = c;
    if (num_rows_ > std::numeric_limits<int64_t>::max() - rb->length()) {
      return Status::InvalidData("{}: row count overflows", path_);
    }
    num_rows_ += rb->length();
    batches_.push_back(BatchInfo{rb->length(), rb, data + offset + meta_length, msg->body_length()});
  }
  return Status::Ok();
}

Result<RecordBatch> ShardReader::ReadBatch(int i) const {
  if (i < 0 || i >= num_batches()) {
    return Status::OutOfRange("{}: record batch {} requested, the file has {}", path_, i, num_batches());
  }
  const BatchInfo& info = batches_[i];
  const auto* msg = static_cast<const fb::RecordBatch*>(info.message);
  Compression c = Compression::kNone;
  if (msg->compression()) {
    c = msg->compression()->codec() == fb::CompressionType::ZSTD ? Compression::kZstd : Compression::kLz4Frame;
  }
  RecordBatch batch;
  batch.num_rows = info.num_rows;
  BatchDecoder decoder(path_, i, msg, info.body, info.body_length, c, options_, &batch);
  RETURN_IF_ERROR(decoder.Decode(schema_));
  return batch;
}

Result<std::vector<std::optional<std::string>>> ReadStringColumn(const ShardReader& reader, std::string_view name) {
  ASSIGN_OR_RETURN(const int c, reader.ColumnIndex(name));
  std::vector<std::optional<std::string>> out;
  out.reserve(static_cast<size_t>(reader.num_rows()));
  for (int b = 0; b < reader.num_batches(); ++b) {
    ASSIGN_OR_RETURN(RecordBatch batch, reader.ReadBatch(b));
    ASSIGN_OR_RETURN(StringView v, AsString(batch.column(c)));
    for (int64_t i = 0; i < v.length; ++i) {
      out.push_back(v.IsValid(i) ? std::optional<std::string>(std::string(v[i])) : std::nullopt);
    }
  }
  return out;
}

}  // namespace navidrive::shard
