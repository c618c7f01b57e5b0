// The shards of one run beside the clips shard (commands, reasons, actions, predictions) share its
// rows, keyed by token. What they have in common is read here once: a token column plus one
// string column, and the row-alignment check against the clips.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "util/status.h"

namespace navidrive::clip {

struct TokenStrings {
  std::string path;
  std::vector<std::optional<std::string>> tokens;  // nullopt for a null
  std::vector<std::optional<std::string>> values;
};

enum class KindCheck {
  kDeclared,  // the shard must match the declared schema of its kind (CheckDeclared)
  kWarn,      // any shard with the columns is read; a schema name of another kind is logged
};

// token and `column` of every row of the shard at `path`, of the declared `kind` ("commands":
// "command", "reasons": "text").
Result<TokenStrings> ReadTokenStrings(const std::string& path, std::string_view kind, std::string_view column,
                                      KindCheck check = KindCheck::kDeclared);

// The reasons shard: token, text and, when the shard has it, the Navigator's parsed action.
struct ReasonRows {
  TokenStrings text;
  std::optional<std::vector<std::optional<std::string>>> action;
};
Result<ReasonRows> ReadReasons(const std::string& path, KindCheck check = KindCheck::kDeclared);

// The actions shard: per row the (a, kappa) pairs of actions_future (none for a null row).
struct ActionRows {
  std::string path;
  std::vector<std::optional<std::string>> tokens;
  std::vector<std::vector<std::array<double, 2>>> pairs;
  std::vector<uint8_t> valid;  // 0 where actions_future is null
  // The optional actions_past column (action-fit, import-navidrive): empty without it.
  std::vector<std::vector<std::array<double, 2>>> past;
};
Result<ActionRows> ReadActions(const std::string& path);

// `tokens` (of the shard at `path`) are the clips' tokens, row for row; the error names the first
// row that differs, or both row counts.
Status CheckRowAligned(const std::vector<std::string>& clip_tokens, const std::string& clips_path,
                       const std::vector<std::optional<std::string>>& tokens, const std::string& path);


}  // namespace navidrive::clip
