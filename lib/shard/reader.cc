#include "shard/reader.h"

#include <cstring>
#include <limits>

#include "File_generated.h"
#include "Message_generated.h"
#include "shard/batch_decoder.h"
#include "shard/fb_schema.h"
#include "shard/format.h"
#include "shard/layouts.h"

namespace navidrive::shard {
namespace fb = arrowfb;

// How the file stores each field, and its dictionaries decoded.
struct ShardReader::State {
  std::vector<internal::FieldLayout> layouts;
  internal::Dictionaries dictionaries;
};

namespace internal {

// The mapped file as the message readers see it.
struct FileBytes {
  const std::string& path;
  const uint8_t* data;
  int64_t data_end;  // where the footer starts
  std::vector<std::vector<uint64_t>>* aligned_copies;

  // Flatbuffer accessors load scalars in place, so a flatbuffer must sit 8-byte aligned.
  const uint8_t* Aligned(const uint8_t* p, int64_t n) const {
    if (reinterpret_cast<uintptr_t>(p) % 8 == 0) return p;
    aligned_copies->emplace_back(static_cast<size_t>((n + 7) / 8));
    std::memcpy(aligned_copies->back().data(), p, static_cast<size_t>(n));
    return reinterpret_cast<const uint8_t*>(aligned_copies->back().data());
  }
};

}  // namespace internal

namespace {

using internal::FileBytes;

// Longer arrays than this (2^48 items) cannot come from a real file; bounding them keeps every
// size computation below far from int64 overflow.
constexpr int64_t kMaxLength = int64_t{1} << 48;

using format::InRange;
using format::LoadI32;

struct MessageRef {
  const fb::Message* message;
  const uint8_t* body;
};

// The message a footer block points at, verified; `what` names it ("record batch 2").
Result<MessageRef> ReadMessage(const FileBytes& f, const fb::Block& b, const std::string& what) {
  const int64_t offset = b.offset();
  const int64_t meta_length = b.meta_data_length();
  const int64_t body_length = b.body_length();
  if (meta_length < 8 || !InRange(offset, meta_length, f.data_end) ||
      !InRange(offset + meta_length, body_length, f.data_end)) {
    return Status::InvalidData("{}: {} block (offset {}, metadata {}, body {}) lies outside the data region [8, {})",
                               f.path, what, offset, meta_length, body_length, f.data_end);
  }
  const uint8_t* msg_start = f.data + offset;
  int64_t prefix = 4;
  int64_t fb_length = LoadI32(msg_start);
  if (static_cast<uint32_t>(fb_length) == format::kContinuation) {
    prefix = 8;
    fb_length = LoadI32(msg_start + 4);
  }
  if (fb_length <= 0 || fb_length > meta_length - prefix) {
    return Status::InvalidData("{}: {}: message length {} does not fit its {}-byte metadata block", f.path, what,
                               fb_length, meta_length);
  }
  const uint8_t* fb_bytes = f.Aligned(msg_start + prefix, fb_length);
  flatbuffers::Verifier verifier(fb_bytes, static_cast<size_t>(fb_length), 64, 1000000);
  if (!fb::VerifyMessageBuffer(verifier)) {
    return Status::InvalidData("{}: {}: message at offset {} is corrupt (flatbuffer verification failed)", f.path,
                               what, offset);
  }
  const fb::Message* msg = fb::GetMessage(fb_bytes);
  if (msg->body_length() < 0 || msg->body_length() > body_length) {
    return Status::InvalidData("{}: {}: message body of {} bytes exceeds the block's {}", f.path, what,
                               msg->body_length(), body_length);
  }
  return MessageRef{msg, f.data + offset + meta_length};
}

Status CheckRecordBatch(const fb::RecordBatch* rb, const std::string& path, const std::string& what) {
  if (rb->length() < 0 || rb->length() > kMaxLength) {
    return Status::InvalidData("{}: {}: invalid row count {}", path, what, rb->length());
  }
  return Status::Ok();
}

Result<Compression> CompressionOf(const fb::RecordBatch* rb, const std::string& path, const std::string& what) {
  const fb::BodyCompression* bc = rb->compression();
  if (bc == nullptr) return Compression::kNone;
  if (bc->method() != fb::BodyCompressionMethod::BUFFER) {
    return Status::Unimplemented("{}: {}: unknown body compression method", path, what);
  }
  if (bc->codec() == fb::CompressionType::ZSTD) return Compression::kZstd;
  if (bc->codec() == fb::CompressionType::LZ4_FRAME) return Compression::kLz4Frame;
  return Status::Unimplemented("{}: {}: unknown compression codec {}", path, what, static_cast<int>(bc->codec()));
}

// The value field and layout of each dictionary id the schema uses.
struct DictionaryField {
  const Field* field;
  internal::FieldLayout values;  // the dictionary batch's layout of the values
};

Status CollectDictionaryFields(const Field& f, const internal::FieldLayout& layout, const std::string& path,
                               std::map<int64_t, DictionaryField>* out) {
  if (layout.dictionary) {
    internal::FieldLayout values = layout;
    values.dictionary = false;
    const auto [it, inserted] = out->emplace(layout.dictionary_id, DictionaryField{&f, values});
    if (!inserted && (!it->second.field->type.Equals(f.type) || it->second.values.layout != values.layout)) {
      return Status::InvalidData("{}: columns '{}' and '{}' share dictionary {} but differ in type", path,
                                 it->second.field->name, f.name, layout.dictionary_id);
    }
  }
  for (size_t i = 0; i < f.type.children.size(); ++i) {
    NAVI_RETURN_IF_ERROR(CollectDictionaryFields(f.type.children[i], layout.children[i], path, out));
  }
  return Status::Ok();
}

}  // namespace

ShardReader::~ShardReader() = default;

Result<std::unique_ptr<ShardReader>> ShardReader::Open(const std::string& path, ReaderOptions options) {
  std::unique_ptr<ShardReader> r(new ShardReader());
  r->path_ = path;
  r->options_ = options;
  r->state_ = std::make_unique<State>();
  NAVI_ASSIGN_OR_RETURN(r->file_, MappedFile::Open(path));
  NAVI_RETURN_IF_ERROR(r->Init());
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
  const FileBytes bytes{path_, data, footer_offset, &aligned_copies_};
  const uint8_t* footer_bytes = bytes.Aligned(data + footer_offset, footer_length);
  flatbuffers::Verifier footer_verifier(footer_bytes, static_cast<size_t>(footer_length), 64, 1000000);
  if (!fb::VerifyFooterBuffer(footer_verifier)) {
    return Status::InvalidData("{}: footer at offset {} is corrupt (flatbuffer verification failed)", path_,
                               footer_offset);
  }
  const fb::Footer* footer = fb::GetFooter(footer_bytes);
  NAVI_ASSIGN_OR_RETURN(schema_, internal::ParseSchema(footer->schema(), path_, &state_->layouts));
  NAVI_RETURN_IF_ERROR(ReadDictionaries(footer, bytes));
  return IndexRecordBatches(footer, bytes);
}

Status ShardReader::IndexRecordBatches(const fb::Footer* footer, const FileBytes& bytes) {
  const auto* blocks = footer->record_batches();
  const size_t num_blocks = blocks ? blocks->size() : 0;
  batches_.reserve(num_blocks);
  for (size_t i = 0; i < num_blocks; ++i) {
    const std::string what = fmt::format("record batch {}", i);
    NAVI_ASSIGN_OR_RETURN(const MessageRef m, ReadMessage(bytes, internal::LoadElement<fb::Block>(blocks, static_cast<int64_t>(i)), what));
    const fb::RecordBatch* rb = m.message->header_as_RecordBatch();
    if (rb == nullptr) {
      return Status::InvalidData("{}: {}: message is a {}, not a record batch", path_, what,
                                 fb::EnumNameMessageHeader(m.message->header_type()));
    }
    NAVI_RETURN_IF_ERROR(CheckRecordBatch(rb, path_, what));
    NAVI_ASSIGN_OR_RETURN(const Compression c, CompressionOf(rb, path_, what));
    if (i == 0) compression_ = c;
    if (num_rows_ > std::numeric_limits<int64_t>::max() - rb->length()) {
      return Status::InvalidData("{}: row count overflows", path_);
    }
    num_rows_ += rb->length();
    batches_.push_back(BatchInfo{rb->length(), rb, m.body, m.message->body_length(), c});
  }
  return Status::Ok();
}

// Every dictionary batch, decoded into the plain layout, deltas appended in footer order (the
// file format allows deltas, not replacements).
Status ShardReader::ReadDictionaries(const fb::Footer* footer, const FileBytes& bytes) {
  std::map<int64_t, DictionaryField> fields;
  for (size_t i = 0; i < schema_.fields.size(); ++i) {
    NAVI_RETURN_IF_ERROR(CollectDictionaryFields(schema_.fields[i], state_->layouts[i], path_, &fields));
  }
  const auto* blocks = footer->dictionaries();
  const size_t num_blocks = blocks ? blocks->size() : 0;
  for (size_t i = 0; i < num_blocks; ++i) {
    const std::string what = fmt::format("dictionary batch {}", i);
    NAVI_ASSIGN_OR_RETURN(const MessageRef m, ReadMessage(bytes, internal::LoadElement<fb::Block>(blocks, static_cast<int64_t>(i)), what));
    const fb::DictionaryBatch* db = m.message->header_as_DictionaryBatch();
    if (db == nullptr || db->data() == nullptr) {
      return Status::InvalidData("{}: {}: message is a {}, not a dictionary batch", path_, what,
                                 db ? "dictionary batch without data" : fb::EnumNameMessageHeader(m.message->header_type()));
    }
    const auto field = fields.find(db->id());
    if (field == fields.end()) {
      return Status::InvalidData("{}: {}: dictionary id {} belongs to no column", path_, what, db->id());
    }
    const bool known = state_->dictionaries.count(db->id()) > 0;
    if (known && !db->is_delta()) {
      return Status::InvalidData("{}: {}: dictionary {} is given again without isDelta (the IPC file format allows "
                                 "delta dictionaries, not replacements)",
                                 path_, what, db->id());
    }
    NAVI_RETURN_IF_ERROR(CheckRecordBatch(db->data(), path_, what));
    NAVI_ASSIGN_OR_RETURN(const Compression c, CompressionOf(db->data(), path_, what));
    RecordBatch values;
    values.num_rows = db->data()->length();
    const internal::BatchSource source{db->data(), m.body, m.message->body_length(), c};
    internal::BatchDecoder decoder(fmt::format("{}: {} (id {})", path_, what, db->id()), source, options_,
                                   state_->dictionaries, &values);
    decoder.SkipUtf8Check();
    const std::vector<Field> value_field{*field->second.field};  // outlives the decoded values
    NAVI_RETURN_IF_ERROR(decoder.Decode(value_field, {field->second.values}));
    NAVI_RETURN_IF_ERROR(internal::AppendToDictionary(values.columns[0], &state_->dictionaries[db->id()]));
  }
  return Status::Ok();
}

Result<RecordBatch> ShardReader::ReadBatch(int i) const {
  if (i < 0 || i >= num_batches()) {
    return Status::OutOfRange("{}: record batch {} requested, the file has {}", path_, i, num_batches());
  }
  const BatchInfo& info = batches_[i];
  RecordBatch batch;
  batch.num_rows = info.num_rows;
  const internal::BatchSource source{static_cast<const fb::RecordBatch*>(info.message), info.body, info.body_length,
                                     info.compression};
  internal::BatchDecoder decoder(fmt::format("{}: record batch {}", path_, i), source, options_,
                                 state_->dictionaries, &batch);
  NAVI_RETURN_IF_ERROR(decoder.Decode(schema_.fields, state_->layouts));
  return batch;
}

Result<std::vector<std::optional<std::string>>> ReadStringColumn(const ShardReader& reader, std::string_view name) {
  NAVI_ASSIGN_OR_RETURN(const int c, reader.ColumnIndex(name));
  std::vector<std::optional<std::string>> out;
  for (int b = 0; b < reader.num_batches(); ++b) {
    NAVI_ASSIGN_OR_RETURN(RecordBatch batch, reader.ReadBatch(b));
    NAVI_ASSIGN_OR_RETURN(StringView v, AsString(batch.column(c)));
    // Row counts are only known to fit the file once a batch is decoded: a corrupt footer's
    // must not size an allocation.
    out.reserve(out.size() + static_cast<size_t>(v.length));
    for (int64_t i = 0; i < v.length; ++i) {
      out.push_back(v.IsValid(i) ? std::optional<std::string>(std::string(v[i])) : std::nullopt);
    }
  }
  return out;
}

}  // namespace navidrive::shard
