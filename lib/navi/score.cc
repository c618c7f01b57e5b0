#include "navi/score.h"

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

namespace {

// Every cue of one Action, scored on each axis against the command.
void ScoreAxes(command::Command cmd, const std::string& action, ScoreReport* r) {
  const ActionCues cues = FindCues(action);
  const bool stop = cmd == command::Command::kDecelerateStop;
  ++r->longitudinal[stop ? 1 : 0][cues.slow ? 1 : 0];
  if (stop) return;  // a stop says nothing of the side
  const int truth = cmd == command::Command::kHardLeft || cmd == command::Command::kSlightLeft     ? 0
                    : cmd == command::Command::kHardRight || cmd == command::Command::kSlightRight ? 2
                                                                                                   : 1;
  ++r->lateral[truth][static_cast<int>(LateralOf(cues))];
}

template <size_t N, size_t M>
int64_t Total(const std::array<std::array<int64_t, M>, N>& table) {
  int64_t n = 0;
  for (const auto& row : table) {
    for (int64_t v : row) n += v;
  }
  return n;
}

}  // namespace

int64_t ScoreReport::longitudinal_n() const { return Total(longitudinal); }
int64_t ScoreReport::lateral_n() const { return Total(lateral); }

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
  auto share = [](int64_t a, int64_t n) { return n ? 100.0 * a / n : 0.0; };
  out += "Every cue of the Action, per axis:\n";
  out += fmt::format("  longitudinal (decelerates or not vs Decelerate_Stop or not): {} of {} agree ({:.1f} %)\n",
                     longitudinal_agree(), longitudinal_n(), share(longitudinal_agree(), longitudinal_n()));
  out += fmt::format("    Decelerate_Stop: {} of {} say slow/stop; other commands: {} of {} say none\n",
                     longitudinal[1][1], longitudinal[1][0] + longitudinal[1][1], longitudinal[0][0],
                     longitudinal[0][0] + longitudinal[0][1]);
  out += fmt::format("  lateral (moving clips: the side named vs the command's): {} of {} agree ({:.1f} %)\n",
                     lateral_agree(), lateral_n(), share(lateral_agree(), lateral_n()));
  out += fmt::format("    {:<16}", "");
  for (auto name : kLateralNames) out += fmt::format("{:>12}", name);
  out += "\n";
  for (int c = 0; c < 3; ++c) {
    out += fmt::format("    {:<16}", kLateralNames[c]);
    for (int64_t v : lateral[c]) out += fmt::format("{:>12}", v);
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
  j["longitudinal"] = {{"n", longitudinal_n()},
                       {"agree", longitudinal_agree()},
                       {"agreement", longitudinal_n() ? static_cast<double>(longitudinal_agree()) / longitudinal_n() : 0.0},
                       {"confusion", {{"not_stop", {{"not_slow", longitudinal[0][0]}, {"slow", longitudinal[0][1]}}},
                                      {"stop", {{"not_slow", longitudinal[1][0]}, {"slow", longitudinal[1][1]}}}}}};
  nlohmann::json lat = nlohmann::json::object();
  for (int c = 0; c < 3; ++c) {
    nlohmann::json row = nlohmann::json::object();
    for (int p = 0; p < kNumLateral; ++p) row[std::string(kLateralNames[p])] = lateral[c][p];
    lat[std::string(kLateralNames[c])] = row;
  }
  j["lateral"] = {{"n", lateral_n()},
                  {"agree", lateral_agree()},
                  {"agreement", lateral_n() ? static_cast<double>(lateral_agree()) / lateral_n() : 0.0},
                  {"confusion", lat}};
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
    if (action) ScoreAxes(it->second, *action, &r);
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
