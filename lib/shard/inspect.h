// What the `shard` tool shows: values as JSON or CSV, per-column statistics, validation and a
// row/column diff with float tolerance. In lib/ so that tests reach it.
#pragma once

#include <cstdio>
#include <string>

#include "shard/reader.h"
#include "shard/writer.h"
#include "util/status.h"

namespace navidrive::shard {

// One value as JSON: numbers, strings, arrays for lists, objects for structs, null for nulls.
// Non-finite floats become the strings "NaN", "Infinity", "-Infinity" (JSON has no such numbers).
void AppendValueJson(const ArrayData& array, int64_t row, std::string* out);

enum class RowFormat { kJsonl, kCsv };

struct DumpOptions {
  RowFormat format = RowFormat::kJsonl;
  int64_t offset = 0;
  int64_t limit = -1;  // -1: all rows
  bool header = true;  // CSV header line
};
Status DumpRows(const ShardReader& reader, const DumpOptions& options, std::FILE* out);

// Text: one line per column with type, nulls, min/max (over leaf values of nested numbers; string
// lengths for utf8/binary), and the metadata.
Result<std::string> ComputeStats(const ShardReader& reader);

// Reads every batch with full validation and checks the declared schema when the shard names
// one. Returns a one-line summary.
Result<std::string> ValidateShard(const std::string& path);

struct DiffOptions {
  double abs_tolerance = 0.0;
  double rel_tolerance = 0.0;
  int max_reported = 20;   // differing cells listed in full
  bool metadata = false;   // also compare schema metadata
};
struct DiffResult {
  bool equal = true;
  std::string report;
};
Result<DiffResult> DiffShards(const ShardReader& a, const ShardReader& b, const DiffOptions& options);

}  // namespace navidrive::shard

namespace navidrive::shard {

// Joins shards of different runs (two scene lists, two halves of a prediction run) into one: the
// columns and declared kind must match and no token may appear twice; the output's metadata
// lists every source's (navidrive.union_sources: path, rows, metadata). With common_columns the
// columns may differ: the output keeps the first input's columns that every input has with the
// same type (the others are logged; the kind's required columns must be among the kept), e.g.
// nusc-slice's clips with import-navidrive's, which carry fewer columns.
Status UnionShards(const std::vector<std::string>& inputs, const std::string& out_path, const WriterOptions& options,
                   bool common_columns = false);

// Concatenates shards of one schema, in the order given, into `out_path`, re-batched to
// options.batch_rows — so parts written with --shard I/N merge into exactly the file an unsharded
// run writes. The output keeps the first input's schema metadata.
Status ConcatShards(const std::vector<std::string>& inputs, const std::string& out_path, const WriterOptions& options);

}  // namespace navidrive::shard
