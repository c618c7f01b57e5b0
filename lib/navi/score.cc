#include "navi/score.h"

#include <cctype>
#include <map>
#include <vector>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "clip/row_shards.h"
#include "command/commands_shard.h"
#include "navi/clip_input.h"
#include "navi/sections.h"
#include "shard/declared.h"
#include "shard/reader.h"
#include "util/file.h"
#include "util/logging.h"

namespace navidrive::navi {
namespace {

struct Cue {
  std::string text;
  Intent intent;
  bool stem;  // matches a word prefix ("decelerat" in "decelerate")
};

std::vector<Cue> MakeCues() {
  std::vector<Cue> cues;
  const char* verbs[] = {"turn",  "turning", "bear",  "bearing", "veer",  "veering", "steer", "steering",
                         "merge", "merging", "shift", "shifting", "move", "moving",  "curve", "curving",
                         "head",  "heading", "go",    "make a",  "keep",  "swerve",  "nudge"};
  const char* mods[] = {" ", " slightly ", " to the ", " gently ", " slightly to the ", " sharply "};
  for (const char* side : {"left", "right"}) {
    const Intent in = side[0] == 'l' ? Intent::kLeft : Intent::kRight;
    for (const char* v : verbs) {
      for (const char* m : mods) cues.push_back({fmt::format("{}{}{}", v, m, side), in, false});
    }
    for (const char* pattern : {"{} turn", "{}-hand turn", "{} hand turn", "slight {}", "hard {}", "into the {} lane",
                                "change lanes to the {}", "lane change to the {}", "{} lane change",
                                "change to the {} lane"}) {
      cues.push_back({fmt::format(fmt::runtime(pattern), side), in, false});
    }
  }
  for (const char* s : {"stop", "slow", "decelerat", "brak", "yield", "halt", "wait", "reduce speed", "reducing speed",
                        "reduce your speed", "remain stationary", "remain stopped", "hold position", "give way",
                        "ease off"}) {
    cues.push_back({s, Intent::kStopSlow, true});
  }
  for (const char* s : {"straight", "maintain", "continu", "proceed", "follow", "keep going", "keep driving",
                        "keep moving", "accelerat", "speed up", "cruise", "drive forward", "move forward",
                        "stay in", "pull away", "keep in lane", "keep the lane", "keep to the lane", "keep a steady", "keep a constant",
                        "keep its lane", "keep your lane", "keep the current", "keep pace", "go ahead"}) {
    cues.push_back({s, Intent::kKeep, true});
  }
  return cues;
}

bool IsWordChar(char c) { return std::isalnum(static_cast<unsigned char>(c)) != 0; }

}  // namespace

Intent ClassifyAction(std::string_view action) {
  static const std::vector<Cue> cues = MakeCues();
  std::string s(action);
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  size_t best = std::string::npos, best_len = 0;
  Intent intent = Intent::kUnknown;
  for (const Cue& cue : cues) {
    size_t pos = 0;
    while ((pos = s.find(cue.text, pos)) != std::string::npos) {
      const bool start_ok = pos == 0 || !IsWordChar(s[pos - 1]);
      const size_t end = pos + cue.text.size();
      const bool end_ok = cue.stem || end == s.size() || !IsWordChar(s[end]);
      if (start_ok && end_ok) {
        if (pos < best || (pos == best && cue.text.size() > best_len)) {
          best = pos;
          best_len = cue.text.size();
          intent = cue.intent;
        }
        break;
      }
      ++pos;
    }
  }
  return intent;
}

Intent IntentOfCommand(command::Command command) {
  switch (command) {
    case command::Command::kHardLeft:
    case command::Command::kSlightLeft:
      return Intent::kLeft;
    case command::Command::kKeepStraight:
      return Intent::kKeep;
    case command::Command::kSlightRight:
    case command::Command::kHardRight:
      return Intent::kRight;
    case command::Command::kDecelerateStop:
      return Intent::kStopSlow;
  }
  return Intent::kUnknown;
}

Status ScoreOptions::Check() const {
  if (reasons_path.empty() || commands_path.empty()) {
    return Status::InvalidArgument("score needs --reasons and --commands");
  }
  return CheckOutputsDistinct({{"--json", json_out}}, {{"--reasons", reasons_path}, {"--commands", commands_path}});
}

std::string ScoreReport::ToText() const {
  std::string out = fmt::format("Navigator action vs ground-truth motion (command): {} of {} agree ({:.1f} %)\n", agree,
                                n, 100.0 * agreement());
  out += fmt::format("  rows without an Action section: {}; reasons rows with no command: {}\n", no_action,
                     unmatched_tokens);
  out += "  per class (recall: share of clips of that motion whose action says so):\n";
  for (int c = 0; c < 4; ++c) {
    int64_t total = 0;
    for (int64_t v : confusion[c]) total += v;
    out += fmt::format("    {:<10} {:>5} clips, {:>5} agree ({:5.1f} %)\n", kIntentNames[c], total, confusion[c][c],
                       total ? 100.0 * confusion[c][c] / total : 0.0);
  }
  out += "  confusion (rows: command class, columns: action class):\n";
  out += fmt::format("    {:<16}", "");
  for (auto name : kIntentNames) out += fmt::format("{:>10}", name);
  out += "\n";
  for (int c = 0; c < 4; ++c) {
    out += fmt::format("    {:<16}", kIntentNames[c]);
    for (int64_t v : confusion[c]) out += fmt::format("{:>10}", v);
    out += "\n";
  }
  out += "  by command:\n";
  for (int c = 0; c < command::kNumCommands; ++c) {
    out += fmt::format("    {:<16}", command::kCommandNames[c]);
    for (int64_t v : by_command[c]) out += fmt::format("{:>10}", v);
    out += "\n";
  }
  return out;
}

std::string ScoreReport::ToJson() const {
  nlohmann::json j;
  j["n"] = n;
  j["agree"] = agree;
  j["agreement"] = agreement();
  j["no_action"] = no_action;
  j["unmatched_tokens"] = unmatched_tokens;
  j["classes"] = std::vector<std::string>(kIntentNames.begin(), kIntentNames.end());
  nlohmann::json conf = nlohmann::json::object();
  nlohmann::json per = nlohmann::json::object();
  for (int c = 0; c < 4; ++c) {
    nlohmann::json row = nlohmann::json::object();
    int64_t total = 0;
    for (int p = 0; p < kNumIntents; ++p) {
      row[std::string(kIntentNames[p])] = confusion[c][p];
      total += confusion[c][p];
    }
    conf[std::string(kIntentNames[c])] = row;
    per[std::string(kIntentNames[c])] = {{"n", total},
                                         {"agree", confusion[c][c]},
                                         {"recall", total ? static_cast<double>(confusion[c][c]) / total : 0.0}};
  }
  j["confusion"] = conf;
  j["per_class"] = per;
  nlohmann::json bc = nlohmann::json::object();
  for (int c = 0; c < command::kNumCommands; ++c) {
    nlohmann::json row = nlohmann::json::object();
    for (int p = 0; p < kNumIntents; ++p) row[std::string(kIntentNames[p])] = by_command[c][p];
    bc[std::string(command::kCommandNames[c])] = row;
  }
  j["by_command"] = bc;
  return j.dump(2) + "\n";
}

Result<ScoreReport> RunScore(const ScoreOptions& o) {
  NAVI_RETURN_IF_ERROR(o.Check());
  NAVI_ASSIGN_OR_RETURN(command::CommandRows commands, command::ReadCommands(o.commands_path));
  std::map<std::string, command::Command> command_of;
  for (size_t i = 0; i < commands.tokens.size(); ++i) command_of[commands.tokens[i]] = commands.commands[i];

  NAVI_ASSIGN_OR_RETURN(clip::ReasonRows reasons, clip::ReadReasons(o.reasons_path));
  const clip::TokenStrings& texts = reasons.text;

  ScoreReport r;
  for (size_t i = 0; i < texts.tokens.size(); ++i) {
    auto it = command_of.find(texts.tokens[i].value_or(""));
    if (it == command_of.end()) {
      ++r.unmatched_tokens;
      continue;
    }
    std::optional<std::string> action;
    if (reasons.action && (*reasons.action)[i]) {
      action = *(*reasons.action)[i];
    } else if (texts.values[i]) {
      action = ParseSections(*texts.values[i]).action;
    }
    const Intent predicted = action ? ClassifyAction(*action) : Intent::kUnknown;
    if (!action) ++r.no_action;
    const int cmd = static_cast<int>(it->second);
    const Intent gt = IntentOfCommand(it->second);
    ++r.n;
    ++r.confusion[static_cast<int>(gt)][static_cast<int>(predicted)];
    ++r.by_command[cmd][static_cast<int>(predicted)];
    if (predicted == gt) ++r.agree;
  }
  if (r.n == 0) {
    return Status::InvalidData("{} and {} share no token: nothing to score", o.reasons_path, o.commands_path);
  }
  if (r.unmatched_tokens > 0) {
    log::Warn("{} rows of {} have no command in {}", r.unmatched_tokens, o.reasons_path, o.commands_path);
  }
  if (!o.json_out.empty()) NAVI_RETURN_IF_ERROR(WriteFileAtomic(o.json_out, r.ToJson()));
  return r;
}

}  // namespace navidrive::navi
