// shard cat --out: shards joined into one file, as a concatenation of the parts of one run or a
// union of different runs.
#include "shard/inspect.h"

#include <algorithm>
#include <map>
#include <string_view>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "shard/declared.h"
#include "shard/metadata.h"
#include "util/logging.h"

namespace navidrive::shard {
namespace {

// The same declared kind, and (unless `common` keeps only the shared columns) the same column
// names and types.
Status CheckSameSchema(const ShardReader& first, const ShardReader& r, bool common) {
  const Schema& a = first.schema();
  const Schema& b = r.schema();
  bool same = a.fields.size() == b.fields.size();
  for (size_t i = 0; same && i < b.fields.size(); ++i) {
    same = a.fields[i].name == b.fields[i].name && a.fields[i].type.Equals(b.fields[i].type);
  }
  if (!same && !common) {
    return Status::InvalidData("{}: its columns differ from {} (--common-columns keeps the columns both have):\n{}vs\n{}",
                               r.path(), first.path(), b.ToString(), a.ToString());
  }
  if (a.GetMetadata(kMetaSchema) != b.GetMetadata(kMetaSchema)) {
    return Status::InvalidData("{}: schema '{}' differs from {}'s '{}'", r.path(), b.GetMetadata(kMetaSchema).value_or(""),
                               first.path(), a.GetMetadata(kMetaSchema).value_or(""));
  }
  return Status::Ok();
}

// The readers' rows in order, re-batched to options.batch_rows: each of `schema`'s columns from
// the reader's column at its position when that one has its name (a schema like the first's), else
// from the reader's column of that name (--common-columns).
Status WriteConcatenation(const std::vector<std::unique_ptr<ShardReader>>& readers, const std::string& out_path,
                          Schema schema, const WriterOptions& options) {
  std::vector<std::vector<int>> source(readers.size());
  for (size_t i = 0; i < readers.size(); ++i) {
    const auto& fields = readers[i]->schema().fields;
    for (size_t c = 0; c < schema.fields.size(); ++c) {
      const std::string& name = schema.fields[c].name;
      const bool here = c < fields.size() && fields[c].name == name;
      source[i].push_back(here ? static_cast<int>(c) : readers[i]->schema().FieldIndex(name));
    }
  }
  NAVI_ASSIGN_OR_RETURN(auto writer, ShardWriter::Open(out_path, std::move(schema), options));
  RecordBatchBuilder& builder = writer->builder();
  for (size_t i = 0; i < readers.size(); ++i) {
    const auto& r = readers[i];
    for (int b = 0; b < r->num_batches(); ++b) {
      NAVI_ASSIGN_OR_RETURN(RecordBatch batch, r->ReadBatch(b));
      int64_t row = 0;
      while (row < batch.num_rows) {
        const int64_t room = options.batch_rows - builder.num_rows();
        const int64_t n = std::min(room, batch.num_rows - row);
        for (int c = 0; c < builder.num_columns(); ++c) {
          NAVI_RETURN_IF_ERROR(
              AppendSlice(batch.columns[source[i][c]], row, row + n, &builder.column(c)).WithContext(r->path()));
        }
        NAVI_RETURN_IF_ERROR(writer->EndRows(n));
        row += n;
      }
    }
  }
  return writer->Finish();
}

// Every token in one input only: a concatenation or a union of the same file twice, or of a whole
// run and one of its parts, would repeat rows under one token. (A shard may repeat a token in its
// own rows, as eval-l2's per_clip.arrow does, one row per entry; shards without a token column
// are not keyed, and pass.)
Status CheckDistinctTokens(const std::vector<std::unique_ptr<ShardReader>>& readers, std::string_view what) {
  std::map<std::string, size_t, std::less<>> input_of_token;
  for (size_t in = 0; in < readers.size(); ++in) {
    const ShardReader& r = *readers[in];
    if (r.schema().FieldIndex("token") < 0) continue;
    NAVI_ASSIGN_OR_RETURN(auto tokens, ReadStringColumn(r, "token"));
    for (size_t row = 0; row < tokens.size(); ++row) {
      if (!tokens[row]) continue;
      auto [it, added] = input_of_token.emplace(*tokens[row], in);
      if (added || it->second == in) continue;
      return Status::InvalidData("token {} is in both {} and {} (its row {}): {} joins distinct rows (a file, or a "
                                 "whole run and one of its parts, given twice?)",
                                 *tokens[row], readers[it->second]->path(), r.path(), row, what);
    }
  }
  return Status::Ok();
}

// The first reader's columns that every reader has with the same type, in its order; the others
// are logged. A declared kind's required column that is not among them is an error.
Result<Schema> CommonColumns(const std::vector<std::unique_ptr<ShardReader>>& readers) {
  Schema schema = readers[0]->schema();
  std::vector<std::string> dropped;
  std::erase_if(schema.fields, [&](const Field& f) {
    for (const auto& r : readers) {
      const int i = r->schema().FieldIndex(f.name);
      if (i < 0 || !r->schema().fields[i].type.Equals(f.type)) {
        dropped.push_back(fmt::format("{} ({} {})", f.name, r->path(), i < 0 ? "lacks it" : "has another type"));
        return true;
      }
    }
    return false;
  });
  for (const auto& r : readers) {
    for (const Field& f : r->schema().fields) {
      if (readers[0]->schema().FieldIndex(f.name) < 0) dropped.push_back(fmt::format("{} (only in {})", f.name, r->path()));
    }
  }
  if (!dropped.empty()) log::Info("--common-columns: {} columns left out: {}", dropped.size(), fmt::join(dropped, "; "));
  if (const auto kind = schema.GetMetadata(kMetaSchema)) {
    NAVI_RETURN_IF_ERROR(CheckDeclared(schema, "the columns common to the inputs", *kind));
  }
  return schema;
}

}  // namespace

Status UnionShards(const std::vector<std::string>& inputs, const std::string& out_path, const WriterOptions& options,
                   bool common_columns) {
  if (inputs.empty()) return Status::InvalidArgument("no input shards to join");
  ReaderOptions read_options;
  read_options.check_utf8 = true;
  std::vector<std::unique_ptr<ShardReader>> readers;
  nlohmann::ordered_json sources = nlohmann::ordered_json::array();
  for (const std::string& path : inputs) {
    NAVI_ASSIGN_OR_RETURN(auto r, ShardReader::Open(path, read_options));
    if (!readers.empty()) NAVI_RETURN_IF_ERROR(CheckSameSchema(*readers[0], *r, common_columns));
    nlohmann::ordered_json meta = nlohmann::ordered_json::object();
    for (const auto& [k, v] : r->schema().metadata) meta[k] = v;
    sources.push_back({{"path", path}, {"rows", r->num_rows()}, {"metadata", meta}});
    readers.push_back(std::move(r));
  }
  NAVI_RETURN_IF_ERROR(CheckDistinctTokens(readers, "a union"));
  // The first source's schema, its run metadata replaced by every source's: the union was made by
  // none of their runs alone.
  Schema schema = readers[0]->schema();
  if (common_columns) {
    NAVI_ASSIGN_OR_RETURN(schema, CommonColumns(readers));
  }
  const auto kind = schema.GetMetadata(kMetaSchema);
  const auto version = schema.GetMetadata(kMetaSchemaVersion);
  schema.metadata.clear();
  if (kind) schema.SetMetadata(kMetaSchema, *kind);
  if (version) schema.SetMetadata(kMetaSchemaVersion, *version);
  schema.SetMetadata("navidrive.union_sources", sources.dump());
  return WriteConcatenation(readers, out_path, std::move(schema), options);
}

Status ConcatShards(const std::vector<std::string>& inputs, const std::string& out_path, const WriterOptions& options) {
  if (inputs.empty()) return Status::InvalidArgument("no input shards to concatenate");
  std::vector<std::unique_ptr<ShardReader>> readers;
  ReaderOptions read_options;
  read_options.check_utf8 = true;  // no invalid string is copied into the output
  for (const std::string& path : inputs) {
    NAVI_ASSIGN_OR_RETURN(auto r, ShardReader::Open(path, read_options));
    if (!readers.empty()) {
      const Schema& first = readers[0]->schema();
      const Schema& s = r->schema();
      bool same = first.fields.size() == s.fields.size();
      for (size_t i = 0; same && i < s.fields.size(); ++i) {
        same = first.fields[i].name == s.fields[i].name && first.fields[i].type.Equals(s.fields[i].type);
      }
      if (!same) {
        return Status::InvalidData("{}: its columns differ from {}:\n{}vs\n{}", path, inputs[0], s.ToString(),
                                   first.ToString());
      }
      // Parts of one run differ only in their part key.
      auto without_part = [](KeyValueMetadata m) {
        std::erase_if(m, [](const auto& kv) { return kv.first == kMetaPart; });
        return m;
      };
      if (without_part(first.metadata) != without_part(s.metadata)) {
        return Status::InvalidData("{}: its metadata (producer, parameters or input hashes) differs from {}'s", path,
                                   inputs[0]);
      }
      if (first.GetMetadata(kMetaSchema) != s.GetMetadata(kMetaSchema)) {
        return Status::InvalidData("{}: schema '{}' differs from {}'s '{}'", path,
                                   s.GetMetadata(kMetaSchema).value_or(""), inputs[0],
                                   first.GetMetadata(kMetaSchema).value_or(""));
      }
    }
    readers.push_back(std::move(r));
  }
  NAVI_RETURN_IF_ERROR(CheckDistinctTokens(readers, "a concatenation"));
  // Parts of a sharded run must be all of 0/N .. N-1/N, in order; the merged file is whole.
  Schema merged_schema = readers[0]->schema();
  const auto first_part = merged_schema.GetMetadata(kMetaPart);
  if (first_part) {
    const int n = static_cast<int>(readers.size());
    const size_t slash = first_part->find('/');
    const std::string of = slash == std::string::npos ? "?" : first_part->substr(slash + 1);
    if (of != std::to_string(n)) {
      return Status::InvalidData("{} parts given, but {} is part {} (give all parts of one run, in order)", n,
                                 inputs[0], *first_part);
    }
    for (int i = 0; i < n; ++i) {
      const std::string want = std::to_string(i) + "/" + std::to_string(n);
      const std::string have = readers[i]->schema().GetMetadata(kMetaPart).value_or("(none)");
      if (have != want) {
        return Status::InvalidData("{}: is part {}, expected part {} (give all parts of one run, in order)",
                                   inputs[i], have, want);
      }
    }
    std::erase_if(merged_schema.metadata, [](const auto& kv) { return kv.first == kMetaPart; });
  }
  return WriteConcatenation(readers, out_path, std::move(merged_schema), options);
}

}  // namespace navidrive::shard
