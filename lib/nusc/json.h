// Thin helpers over simdjson's ondemand API for the nuScenes tables and JSON Lines files: every
// error names the file, the row and the field. No exceptions (simdjson error codes only).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>

#include <simdjson.h>

// ondemand::parser's layout depends on this macro; lib/nusc is built with it (simdjson::simdjson's
// interface definition), so a translation unit without it would pass a parser of another size.
#ifndef SIMDJSON_THREADS_ENABLED
#error "nusc/json.h needs SIMDJSON_THREADS_ENABLED: link the target to simdjson::simdjson (or navidrive_nusc, which does so PUBLIC)"
#endif

#include "util/status.h"

namespace navidrive::nusc::json {

using Object = simdjson::ondemand::object;
using Value = simdjson::ondemand::value;

// Loads a whole file with simdjson's padding.
Result<simdjson::padded_string> LoadFile(const std::string& path);

// Where a value sits, for messages: "sample.json: row 12 (token abc): field 'timestamp'".
struct Where {
  const std::string* path;
  int64_t row;
  std::string_view token;
  std::string_view field;
  std::string ToString() const;
};

Status ErrorAt(const Where& w, simdjson::error_code e);
Status ErrorAt(const Where& w, const std::string& what);

// The file must be one JSON array of objects; `fn(row, object)` runs for each. The object's
// fields may be read in any order by iterating it once.
Status ForEachObject(const std::string& path, const simdjson::padded_string& text, simdjson::ondemand::parser* parser,
                     const std::function<Status(int64_t row, Object& object)>& fn);
// The same over text.data()[0, len) (len + SIMDJSON_PADDING bytes readable), rows numbered from
// first_row; *rows_out counts them.
Status ForEachObject(const std::string& path, const char* text, size_t len, simdjson::ondemand::parser* parser,
                     const std::function<Status(int64_t row, Object& object)>& fn, int64_t first_row = 0,
                     int64_t* rows_out = nullptr);

// ForEachObject over a file, streamed: files up to 2 * chunk_bytes are read whole; larger ones
// are read chunk_bytes at a time into one reused buffer and each run of complete rows is parsed as
// its own array, so memory stays O(chunk) rather than ~5x the file (text plus simdjson's structural
// index). A chunk ends after a row's closing '}' that a ',' and the next row's '{' follow; a cut
// inside a string is detected (simdjson reports the chunk's unclosed string) and an earlier one
// taken. Rows must be flat objects (no object-valued fields), as in every nuScenes table. Rows
// are numbered across chunks. *hash (when given) receives the XXH3-128 hex digest of the file's
// bytes, equal to HashFile(path).
Status ForEachObjectInFile(const std::string& path, simdjson::ondemand::parser* parser,
                           const std::function<Status(int64_t row, Object& object)>& fn, std::string* hash = nullptr,
                           size_t chunk_bytes = size_t{32} << 20);

Status GetString(Value& v, const Where& w, std::string_view* out);
Status GetInt64(Value& v, const Where& w, int64_t* out);
Status GetDouble(Value& v, const Where& w, double* out);
Status GetBool(Value& v, const Where& w, bool* out);
// An array of exactly `n` numbers (n < 0: up to -n numbers, *count says how many).
Status GetDoubles(Value& v, const Where& w, double* out, int n, int* count = nullptr);

}  // namespace navidrive::nusc::json
