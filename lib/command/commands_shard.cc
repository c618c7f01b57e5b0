#include "command/commands_shard.h"

#include "clip/row_shards.h"

namespace navidrive::command {

Result<CommandRows> ReadCommands(const std::string& path) {
  NAVI_ASSIGN_OR_RETURN(clip::TokenStrings rows, clip::ReadTokenStrings(path, "commands", "command"));
  CommandRows out;
  for (size_t row = 0; row < rows.tokens.size(); ++row) {
    const std::string token = rows.tokens[row].value_or("");
    if (!rows.values[row]) return Status::InvalidData("{}: row {} (token {}): null command", path, row, token);
    auto parsed = ParseCommand(*rows.values[row]);
    if (!parsed.ok()) {
      return Status::InvalidData("{}: row {} (token {}): {}", path, row, token, parsed.status().message());
    }
    out.tokens.push_back(token);
    out.commands.push_back(*parsed);
  }
  return out;
}

}  // namespace navidrive::command
