// The shard kinds declared under schemas/<kind>.json (compiled into the binary): column names,
// types, units and frames. Writers start from ToSchema(); readers call CheckDeclared().
// A column declared "optional" is one some writers add (nusc-slice's cameras, agents, ...): it is
// left out of ToSchema() and CheckDeclared(); the kind's typed reader checks it when present.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "shard/metadata.h"
#include "shard/types.h"
#include "util/status.h"

namespace navidrive::shard {

class ShardReader;
struct RecordBatch;

struct DeclaredColumn {
  std::string name;
  DataType type;
  bool nullable = true;
  bool optional = false;
  std::string unit;
  std::string frame;
  std::string description;
};

struct DeclaredSchema {
  std::string name;
  int version = 0;
  std::string description;
  std::vector<DeclaredColumn> columns;

  // The declared required columns as an Arrow schema (units and frames in field metadata), with
  // navidrive.schema / navidrive.schema_version stamped. Stages may append more columns.
  Schema ToSchema() const;
  const DeclaredColumn* FindColumn(std::string_view column) const;  // nullptr when not declared
  ShardMetadata BaseMetadata(const std::string& producer) const;
};

const std::vector<DeclaredSchema>& DeclaredSchemas();
Result<const DeclaredSchema*> FindDeclaredSchema(std::string_view name);

// Checks a shard's schema (read from `path`) against the declared kind: metadata names the same
// schema and version, every declared required column is present with the declared type. The
// error lists every mismatch.
Status CheckDeclared(const Schema& schema, const std::string& path, std::string_view kind);

// Refuses a null in a required column the kind declares not null (a shard edited in polars, say):
// names the file, the column, the row (`first_row` is the batch's first) and its token. Optional
// columns are their typed readers' to check.
Status CheckDeclaredNotNull(const RecordBatch& batch, const Schema& schema, const std::string& path,
                            std::string_view kind, int64_t first_row);
// The same over every batch of `reader`.
Status CheckDeclaredNotNull(const ShardReader& reader, std::string_view kind);

}  // namespace navidrive::shard
