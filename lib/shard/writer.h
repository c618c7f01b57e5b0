// Streaming writer of Arrow IPC files (Feather V2). Rows are appended through the column
// builders; every `batch_rows` rows become one record batch on disk, so memory is bounded by one
// batch. Buffers are 64-byte aligned in the file. The file appears under its final name only when
// Finish() succeeds (temp file in the same directory, fsync, rename).
#pragma once

#include <memory>
#include <string>

#include "shard/builder.h"
#include "shard/compression.h"
#include "shard/types.h"
#include "util/file.h"
#include "util/status.h"

namespace navidrive::shard {

struct WriterOptions {
  int64_t batch_rows = 65536;
  Compression compression = Compression::kNone;
  int compression_level = -1;  // -1: the codec's default (zstd 3, lz4 0 = fast); zstd 1..19, lz4 0..12
  Status Check() const;
};

class ShardWriter {
 public:
  static Result<std::unique_ptr<ShardWriter>> Open(const std::string& path, Schema schema,
                                                   WriterOptions options = {});
  ~ShardWriter();  // without Finish(), the temp file is removed and nothing appears at `path`
  ShardWriter(const ShardWriter&) = delete;
  ShardWriter& operator=(const ShardWriter&) = delete;

  const Schema& schema() const { return schema_; }
  RecordBatchBuilder& builder() { return builder_; }
  template <typename B>
  B& column(std::string_view name) {
    return builder_.column<B>(name);
  }

  // Call after appending `n` complete rows to every column; writes a batch when it is full.
  Status EndRows(int64_t n = 1);
  // Writes whatever rows are pending as a (possibly short) batch.
  Status Flush();
  Status Finish();

  int64_t rows_written() const { return rows_written_; }
  int64_t bytes_written() const;
  const std::string& path() const { return path_; }

 private:
  ShardWriter(std::string path, Schema schema, WriterOptions options);
  Status WriteBatch(int64_t num_rows, const std::vector<ArrayData>& columns);

  std::string path_;
  Schema schema_;
  WriterOptions options_;
  RecordBatchBuilder builder_;
  std::unique_ptr<AtomicFile> file_;
  struct Block {
    int64_t offset;
    int32_t meta_data_length;
    int64_t body_length;
  };
  std::vector<Block> blocks_;
  int64_t pending_rows_ = 0;
  int64_t rows_written_ = 0;
  bool finished_ = false;
  std::vector<std::vector<uint8_t>> scratch_;  // compressed buffers of the batch being written
};

}  // namespace navidrive::shard
