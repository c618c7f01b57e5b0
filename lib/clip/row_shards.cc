#include "clip/row_shards.h"

#include "shard/declared.h"
#include "shard/reader.h"
#include "util/logging.h"

namespace navidrive::clip {
namespace {

// Every string a stage reads is valid UTF-8, or the stage would copy it into its output.
shard::ReaderOptions Utf8Checked() {
  shard::ReaderOptions o;
  o.check_utf8 = true;
  return o;
}

}  // namespace

Result<TokenStrings> ReadTokenStrings(const std::string& path, std::string_view kind, std::string_view column,
                                      KindCheck check) {
  NAVI_ASSIGN_OR_RETURN(auto reader, shard::ShardReader::Open(path, Utf8Checked()));
  if (check == KindCheck::kDeclared) {
    NAVI_RETURN_IF_ERROR(shard::CheckDeclared(reader->schema(), path, kind));
    NAVI_RETURN_IF_ERROR(shard::CheckDeclaredNotNull(*reader, kind));
  } else if (auto declared = reader->schema().GetMetadata(shard::kMetaSchema); declared && *declared != kind) {
    log::Warn("{}: schema metadata says '{}', reading it as {}", path, *declared, kind);
  }
  TokenStrings out;
  out.path = path;
  NAVI_ASSIGN_OR_RETURN(out.tokens, shard::ReadStringColumn(*reader, "token"));
  NAVI_ASSIGN_OR_RETURN(out.values, shard::ReadStringColumn(*reader, column));
  return out;
}

Result<ReasonRows> ReadReasons(const std::string& path, KindCheck check) {
  ReasonRows out;
  NAVI_ASSIGN_OR_RETURN(out.text, ReadTokenStrings(path, "reasons", "text", check));
  NAVI_ASSIGN_OR_RETURN(auto reader, shard::ShardReader::Open(path, Utf8Checked()));
  if (reader->schema().FieldIndex("action") >= 0) {
    NAVI_ASSIGN_OR_RETURN(out.action, shard::ReadStringColumn(*reader, "action"));
  }
  return out;
}

namespace {

// Every row of a list<fixed_size_list<float64, 2>> column: its pairs, and 0 where it is null.
Status ReadPairLists(const shard::ShardReader& reader, int c, const std::string& path,
                     std::vector<std::vector<std::array<double, 2>>>* pairs, std::vector<uint8_t>* valid) {
  for (int b = 0; b < reader.num_batches(); ++b) {
    NAVI_ASSIGN_OR_RETURN(shard::RecordBatch batch, reader.ReadBatch(b));
    auto list = shard::AsList(batch.column(c));
    if (!list.ok()) return list.status().WithContext(path);
    auto values = shard::AsFlatFixedSizeList<double>(*list->child, 2);
    if (!values.ok()) return values.status().WithContext(path);
    for (int64_t i = 0; i < list->length; ++i) {
      std::vector<std::array<double, 2>> row;
      if (list->IsValid(i)) {
        for (int64_t k = list->begin(i); k < list->end(i); ++k) row.push_back({(*values)[2 * k], (*values)[2 * k + 1]});
      }
      pairs->push_back(std::move(row));
      if (valid) valid->push_back(list->IsValid(i) ? 1 : 0);
    }
  }
  return Status::Ok();
}

}  // namespace

Result<ActionRows> ReadActions(const std::string& path) {
  NAVI_ASSIGN_OR_RETURN(auto reader, shard::ShardReader::Open(path, Utf8Checked()));
  NAVI_RETURN_IF_ERROR(shard::CheckDeclared(reader->schema(), path, "actions"));
  NAVI_RETURN_IF_ERROR(shard::CheckDeclaredNotNull(*reader, "actions"));
  ActionRows out;
  out.path = path;
  NAVI_ASSIGN_OR_RETURN(out.tokens, shard::ReadStringColumn(*reader, "token"));
  NAVI_ASSIGN_OR_RETURN(const int c, reader->ColumnIndex("actions_future"));
  NAVI_RETURN_IF_ERROR(ReadPairLists(*reader, c, path, &out.pairs, &out.valid));
  if (const int p = reader->schema().FieldIndex("actions_past"); p >= 0) {
    NAVI_RETURN_IF_ERROR(ReadPairLists(*reader, p, path, &out.past, nullptr));
  }
  return out;
}

Status CheckRowAligned(const std::vector<std::string>& clip_tokens, const std::string& clips_path,
                       const std::vector<std::optional<std::string>>& tokens, const std::string& path) {
  if (tokens.size() != clip_tokens.size()) {
    return Status::InvalidData("{} has {} rows but {} has {}: shards of one run must be row-aligned", path,
                               tokens.size(), clips_path, clip_tokens.size());
  }
  for (size_t i = 0; i < tokens.size(); ++i) {
    if (tokens[i] != clip_tokens[i]) {
      return Status::InvalidData("row {}: token {} in {} but {} in {}: shards are not row-aligned", i,
                                 tokens[i].value_or("null"), path, clip_tokens[i], clips_path);
    }
  }
  return Status::Ok();
}

}  // namespace navidrive::clip
