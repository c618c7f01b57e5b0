// navi-gen score: does the Navigator's Action agree with what the ego then did? Each reasoning's
// Action section is classified into stop/slow, keep, left or right by keyword cues (the earliest
// cue in the section wins: "Slow down, then turn left" is stop/slow), and compared with the
// ground-truth motion, the command: Decelerate_Stop -> stop/slow, Keep_Straight -> keep,
// Hard_/Slight_Left -> left, Slight_/Hard_Right -> right.
#pragma once

#include <array>
#include <string>
#include <string_view>

#include "command/command.h"
#include "util/status.h"

namespace navidrive::navi {

enum class Intent { kStopSlow = 0, kKeep, kLeft, kRight, kUnknown };
inline constexpr int kNumIntents = 5;  // the 4 classes + unknown (no cue, no Action section)
inline constexpr std::array<std::string_view, kNumIntents> kIntentNames = {"stop/slow", "keep", "left", "right",
                                                                            "unknown"};

Intent ClassifyAction(std::string_view action_text);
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
  std::string ToText() const;
  std::string ToJson() const;
};

Result<ScoreReport> RunScore(const ScoreOptions& options);

}  // namespace navidrive::navi
