#include "shard/writer.h"

#include <cstring>

#include "File_generated.h"
#include "Message_generated.h"
#include "shard/fb_schema.h"
#include "shard/format.h"

namespace navidrive::shard {
namespace fb = arrowfb;

Status WriterOptions::Check() const {
  if (batch_rows < 1) {
    return Status::InvalidArgument("batch_rows must be at least 1");
  }
  if (compression == Compression::kZstd && compression_level != -1 &&
      (compression_level < 1 || compression_level > 19)) {
    return Status::InvalidArgument("zstd compression level must be in 1..19");
  }
  if (compression == Compression::kLz4Frame && compression_level != -1 &&
      (compression_level < 0 || compression_level > 12)) {
    return Status::InvalidArgument("lz4 compression level must be in 0..12");
  }
  return Status::Ok();
}

ShardWriter::ShardWriter(std::string path, Schema schema, WriterOptions options)
    : path_(std::move(path)), schema_(std::move(schema)), options_(options), builder_(&schema_) {}

ShardWriter::~ShardWriter() = default;

Result<std::unique_ptr<ShardWriter>> ShardWriter::Open(const std::string& path, Schema schema, WriterOptions options) {
  if (Status st = options.Check(); !st.ok()) return Status::InvalidArgument("{}: {}", path, st.message());
  if (schema.fields.empty()) return Status::InvalidArgument("{}: a shard needs at least one column", path);
  std::unique_ptr<ShardWriter> w(new ShardWriter(path, std::move(schema), options));
  NAVI_ASSIGN_OR_RETURN(w->file_, AtomicFile::Create(path));
  NAVI_RETURN_IF_ERROR(w->file_->Write(format::kFileMagicPadded, sizeof(format::kFileMagicPadded)));

  // The stream-format schema message, as Arrow writers put it at the start of a file.
  flatbuffers::FlatBufferBuilder fbb;
  const auto schema_fb = internal::BuildSchema(fbb, w->schema_);
  fbb.Finish(fb::CreateMessage(fbb, fb::MetadataVersion::V5, fb::MessageHeader::Schema, schema_fb.Union(), 0));
  int32_t meta_len = 0;
  NAVI_RETURN_IF_ERROR(format::WriteMessageMetadata(w->file_.get(), fbb.GetBufferPointer(), fbb.GetSize(), &meta_len));
  return w;
}

int64_t ShardWriter::bytes_written() const { return file_ ? file_->position() : 0; }

Status ShardWriter::EndRows(int64_t n) {
  pending_rows_ += n;
  if (pending_rows_ >= options_.batch_rows) return Flush();
  return Status::Ok();
}

Status ShardWriter::Flush() {
  if (finished_) return Status::Internal("{}: write after Finish()", path_);
  if (builder_.num_rows() == 0 && pending_rows_ == 0) return Status::Ok();
  NAVI_RETURN_IF_ERROR(builder_.Validate().WithContext(path_));
  if (builder_.num_rows() != pending_rows_) {
    return Status::Internal("{}: builders hold {} rows, EndRows() counted {}", path_, builder_.num_rows(),
                            pending_rows_);
  }
  const std::vector<ArrayData> columns = builder_.Finish();
  NAVI_RETURN_IF_ERROR(WriteBatch(pending_rows_, columns));
  builder_.Reset();
  pending_rows_ = 0;
  return Status::Ok();
}

namespace {

// Depth-first list of field nodes and buffers, in the order the IPC format lays them out.
void Flatten(const ArrayData& a, std::vector<fb::FieldNode>* nodes, std::vector<BufferView>* buffers) {
  nodes->emplace_back(a.length, a.null_count);
  buffers->push_back(a.null_count > 0 ? a.validity : BufferView{});
  switch (a.type().id) {
    case TypeId::kUtf8:
    case TypeId::kBinary:
      buffers->push_back(a.values);
      buffers->push_back(a.data);
      break;
    case TypeId::kList: buffers->push_back(a.values); break;
    case TypeId::kFixedSizeList:
    case TypeId::kStruct: break;
    default: buffers->push_back(a.values); break;
  }
  for (const ArrayData& c : a.children) Flatten(c, nodes, buffers);
}

}  // namespace

Status ShardWriter::WriteBatch(int64_t num_rows, const std::vector<ArrayData>& columns) {
  std::vector<fb::FieldNode> nodes;
  std::vector<BufferView> buffers;
  for (const ArrayData& c : columns) Flatten(c, &nodes, &buffers);

  // With compression each buffer becomes: int64 uncompressed length, then the frame — or -1 and
  // the raw bytes when compressing does not make it smaller. Empty buffers stay empty.
  const bool compress = options_.compression != Compression::kNone;
  if (compress) {
    scratch_.resize(buffers.size());
    for (size_t i = 0; i < buffers.size(); ++i) {
      std::vector<uint8_t>& out = scratch_[i];
      out.clear();
      if (buffers[i].size == 0) continue;
      out.resize(8);
      const int level = options_.compression_level != -1 ? options_.compression_level
                        : options_.compression == Compression::kZstd ? 3
                                                                     : 0;
      NAVI_RETURN_IF_ERROR(CompressFrame(options_.compression, buffers[i].data, buffers[i].size, level, &out)
                          .WithContext(path_));
      int64_t prefix = buffers[i].size;
      if (static_cast<int64_t>(out.size()) - 8 >= buffers[i].size) {
        out.resize(8);
        out.insert(out.end(), buffers[i].data, buffers[i].data + buffers[i].size);
        prefix = -1;
      }
      std::memcpy(out.data(), &prefix, 8);
      buffers[i] = BufferView{out.data(), static_cast<int64_t>(out.size())};
    }
  }

  std::vector<fb::Buffer> regions;
  regions.reserve(buffers.size());
  int64_t body_length = 0;
  for (const BufferView& b : buffers) {
    regions.emplace_back(body_length, b.size);
    body_length += format::PaddedLength(b.size);
  }

  flatbuffers::FlatBufferBuilder fbb(1024 + 32 * buffers.size());
  flatbuffers::Offset<fb::BodyCompression> compression_fb = 0;
  if (compress) {
    compression_fb = fb::CreateBodyCompression(
        fbb, options_.compression == Compression::kZstd ? fb::CompressionType::ZSTD : fb::CompressionType::LZ4_FRAME,
        fb::BodyCompressionMethod::BUFFER);
  }
  const auto batch_fb = fb::CreateRecordBatch(fbb, num_rows, fbb.CreateVectorOfStructs(nodes),
                                              fbb.CreateVectorOfStructs(regions), compression_fb);
  fbb.Finish(fb::CreateMessage(fbb, fb::MetadataVersion::V5, fb::MessageHeader::RecordBatch, batch_fb.Union(),
                               body_length));

  Block block{file_->position(), 0, body_length};
  NAVI_RETURN_IF_ERROR(format::WriteMessageMetadata(file_.get(), fbb.GetBufferPointer(), fbb.GetSize(),
                                               &block.meta_data_length));
  for (const BufferView& b : buffers) {
    NAVI_RETURN_IF_ERROR(file_->Write(b.data, b.size));
    NAVI_RETURN_IF_ERROR(file_->WriteZeros(format::PaddedLength(b.size) - b.size));
  }
  blocks_.push_back(block);
  rows_written_ += num_rows;
  return Status::Ok();
}

Status ShardWriter::Finish() {
  if (finished_) return Status::Internal("{}: Finish() called twice", path_);
  NAVI_RETURN_IF_ERROR(Flush());
  finished_ = true;
  // End-of-stream marker, then the footer.
  static constexpr uint32_t kEos[2] = {format::kContinuation, 0};
  NAVI_RETURN_IF_ERROR(file_->Write(kEos, sizeof(kEos)));

  flatbuffers::FlatBufferBuilder fbb;
  const auto schema_fb = internal::BuildSchema(fbb, schema_);
  std::vector<fb::Block> blocks;
  for (const Block& b : blocks_) blocks.emplace_back(b.offset, b.meta_data_length, b.body_length);
  std::vector<fb::Block> no_dictionaries;
  fbb.Finish(fb::CreateFooter(fbb, fb::MetadataVersion::V5, schema_fb, fbb.CreateVectorOfStructs(no_dictionaries),
                              fbb.CreateVectorOfStructs(blocks)));
  NAVI_RETURN_IF_ERROR(file_->Write(fbb.GetBufferPointer(), fbb.GetSize()));
  const auto footer_length = static_cast<int32_t>(fbb.GetSize());
  NAVI_RETURN_IF_ERROR(file_->Write(&footer_length, 4));
  NAVI_RETURN_IF_ERROR(file_->Write(format::kFileMagic, 6));
  return file_->Commit();
}

}  // namespace navidrive::shard
