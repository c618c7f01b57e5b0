// --backend replay: the released reasoning of navi/replay.h, matched by sample token.
#include <CLI/CLI.hpp>
#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include <set>

#include "navi/internal/navigators.h"
#include "navi/replay.h"
#include "util/hash.h"
#include "util/logging.h"

namespace navidrive::navi::internal {
namespace {

// " (a, b, c)" of the first 20 tokens, with ", ..." after them when there are more; "" for none.
std::string TokenList(const std::vector<std::string>& tokens) {
  std::string list;
  for (size_t i = 0; i < tokens.size() && i < 20; ++i) list += (i ? ", " : "") + tokens[i];
  if (tokens.empty()) return "";
  return " (" + list + (tokens.size() > 20 ? ", ...)" : ")");
}

class ReplayNavigator final : public Navigator {
 public:
  ReplayNavigator(ReplayTable table, std::string hash) : table_(std::move(table)), hash_(std::move(hash)) {}

  Result<std::vector<NaviRow>> Generate(const std::vector<ClipInput>& clips, NaviGenStats* stats) override {
    std::vector<NaviRow> rows(clips.size());
    std::vector<std::string> missing;
    std::set<std::string> used;
    for (size_t i = 0; i < clips.size(); ++i) {
      auto it = table_.text_by_token.find(clips[i].token);
      if (it == table_.text_by_token.end()) {
        rows[i].error = fmt::format("no reasoning for token {} in {}", clips[i].token, table_.path);
        missing.push_back(clips[i].token);
        continue;
      }
      used.insert(it->first);
      rows[i].SetReply(it->second);
      rows[i].samples.emplace_back(it->second);
    }
    stats->replay_missing = static_cast<int64_t>(missing.size());
    stats->replay_unused = static_cast<int64_t>(table_.text_by_token.size() - used.size());
    LogSummary(static_cast<int64_t>(clips.size()), missing, *stats);
    return rows;
  }

  void AddParams(nlohmann::json*) const override {}

  std::vector<std::pair<std::string, std::string>> InputHashes() const override { return {{"replay", hash_}}; }

 private:
  void LogSummary(int64_t rows, const std::vector<std::string>& missing, const NaviGenStats& stats) const {
    const int64_t matched = rows - stats.replay_missing;
    log::Info("replay {}: {} records; {} of {} clips matched ({:.1f} %), {} clips without reasoning{}; {} records "
              "match no clip of this run",
              table_.path, table_.text_by_token.size(), matched, rows, rows ? 100.0 * matched / rows : 0.0,
              stats.replay_missing, TokenList(missing), stats.replay_unused);
  }

  ReplayTable table_;
  std::string hash_;
};

}  // namespace

Status CheckReplayOptions(const NaviGenOptions& o) {
  if (o.replay_path.empty()) return Status::InvalidArgument("--backend replay needs --replay F.jsonl");
  return Status::Ok();
}

void AddReplayFlags(CLI::App* app, NaviGenOptions* o) {
  app->add_option("--replay", o->replay_path, "Released JSONL (token, reasons) for --backend replay")
      ->check(CLI::ExistingFile);
}

Result<std::unique_ptr<Navigator>> CreateReplayNavigator(const NaviGenOptions& o) {
  NAVI_ASSIGN_OR_RETURN(ReplayTable table, LoadReplay(o.replay_path));
  NAVI_ASSIGN_OR_RETURN(std::string hash, HashFile(o.replay_path));
  if (!table.unusable.empty()) {
    log::Warn("{}: {} unusable lines, e.g. {}", o.replay_path, table.unusable.size(), table.unusable.front());
  }
  if (table.duplicates > 0) log::Warn("{}: {} duplicate tokens (the first record kept)", o.replay_path, table.duplicates);
  return std::unique_ptr<Navigator>(std::make_unique<ReplayNavigator>(std::move(table), std::move(hash)));
}

}  // namespace navidrive::navi::internal
