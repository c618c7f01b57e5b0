#include "clip/row_shards.h"

#include "shard/declared.h"
#include "shard/reader.h"
#include "util/logging.h"

namespace navidrive::clip {

Result<TokenStrings> ReadTokenStrings(const std::string& path, std::string_view kind, std::string_view column,
                                      KindCheck check) {
  ASSIGN_OR_RETURN(auto reader, shard::ShardReader::Open(path));
  if (check == KindCheck::kDeclared) {
    RETURN_IF_ERROR(shard::CheckDeclared(reader->schema(), path, kind));
  } else if (auto declared = reader->schema().GetMetadata(shard::kMetaSchema); declared && *declared != kind) {
    log::Warn("{}: schema metadata says '{}', reading it as {}", path, *declared, kind);
  }
  TokenStrings out;
  out.path = path;
  ASSIGN_OR_RETURN(out.tokens, shard::ReadStringColumn(*reader, "token"));
  ASSIGN_OR_RETURN(out.values, shard::ReadStringColumn(*reader, column));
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
