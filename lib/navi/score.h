// navi-gen score: does the Navigator's Action agree with what the ego then did, the command?
// - One class per Action (action_cues.h: the earliest cue wins) against the command's:
//   Decelerate_Stop -> stop/slow, Keep_Straight -> keep, Hard_/Slight_Left -> left,
//   Slight_/Hard_Right -> right.
// - Per axis, every cue counted: longitudinal, the Action decelerates (any stop / slow cue) or
//   not, against Decelerate_Stop or not; lateral, on the clips that move (any command but
//   Decelerate_Stop), the side the Action names (or straight: none) against left / straight /
//   right of the command.
#pragma once

#include <array>
#include <string>
#include <string_view>

#include "command/command.h"
#include "navi/action_cues.h"
#include "util/status.h"

namespace navidrive::navi {

// The class of a command name ("Keep_Straight" or "<Keep_Straight>"); kUnknown when not one.
Intent IntentOfCommand(command::Command command);

struct ScoreOptions {
  std::string reasons_path;
  std::string commands_path;
  std::string json_out;  // optional: the report as JSON
  Status Check() const;
};

struct ScoreReport {
  int64_t n = 0;  // rows scored (tokens in both shards)
  int64_t agree = 0;
  int64_t no_action = 0;         // reasoning null or without an Action section
  int64_t unmatched_tokens = 0;  // reasons rows whose token is not in the commands shard
  // confusion[command class][predicted], 4 x 5; by_command[6 commands][predicted]
  std::array<std::array<int64_t, kNumIntents>, 4> confusion{};
  std::array<std::array<int64_t, kNumIntents>, 6> by_command{};
  double agreement() const { return n ? static_cast<double>(agree) / n : 0.0; }
  // Per axis, rows with an Action: longitudinal[command decelerates][action decelerates];
  // lateral[command left / straight / right][action's Lateral].
  std::array<std::array<int64_t, 2>, 2> longitudinal{};
  std::array<std::array<int64_t, kNumLateral>, 3> lateral{};
  int64_t longitudinal_n() const;
  int64_t longitudinal_agree() const { return longitudinal[0][0] + longitudinal[1][1]; }
  int64_t lateral_n() const;
  int64_t lateral_agree() const { return lateral[0][0] + lateral[1][1] + lateral[2][2]; }
  std::string ToText() const;
  std::string ToJson() const;
};

Result<ScoreReport> RunScore(const ScoreOptions& options);

}  // namespace navidrive::navi
