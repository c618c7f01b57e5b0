// The typed reader of a commands shard: every row's token and its Command, checked against the
// declared schema. A null or unknown command is an error naming the file, the row and the token.
#pragma once

#include <string>
#include <vector>

#include "command/command.h"
#include "util/status.h"

namespace navidrive::command {

struct CommandRows {
  std::vector<std::string> tokens;
  std::vector<Command> commands;
};

Result<CommandRows> ReadCommands(const std::string& path);

}  // namespace navidrive::command
