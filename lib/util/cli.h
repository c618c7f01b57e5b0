// The command-line conventions every navidrive tool shares (bound in one place, as COLMAP's
// OptionManager does): --help, --version, -v/--verbose, -q/--quiet, effective options logged to
// stderr, exit codes 0 ok / 1 runtime error / 2 usage error, and --shard I/N for per-sample stages.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "util/status.h"

namespace navidrive::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitRuntimeError = 1;
inline constexpr int kExitUsageError = 2;

int ExitCodeFor(const Status& status);

// A deterministic partition of N rows into `count` contiguous parts; part `index` (0-based) gets
// rows [index * N / count, (index + 1) * N / count). Concatenating the parts in index order gives
// the unsharded output back, which is what the merge step relies on.
struct ShardSpec {
  int index = 0;
  int count = 1;

  static Result<ShardSpec> Parse(std::string_view text);  // "I/N", 0 <= I < N
  bool is_whole() const { return count == 1; }
  std::pair<int64_t, int64_t> Range(int64_t total) const;
  std::string ToString() const;
};

class Tool {
 public:
  // Tools whose CLI contract gives --version another meaning (nusc-slice: the nuScenes table
  // version) pass tool_version_flag = "--tool-version"; every other tool keeps --version.
  Tool(std::string name, std::string description, const std::string& tool_version_flag = "--version");

  CLI::App& app() { return app_; }
  // A subcommand with its own flags and body.
  CLI::App* AddSubcommand(const std::string& name, const std::string& description, std::function<Status()> body);
  // The body run when no subcommand is given.
  void SetMainBody(std::function<Status()> body) { main_body_ = std::move(body); }
  // Binds --shard I/N (default 0/1: everything) to *spec on `app` (the tool or a subcommand).
  static void AddShardFlag(CLI::App* app, ShardSpec* spec);
  // Wrappers whose command line is echoed anyway (navi-stage under make) skip the options line.
  void set_log_effective_options(bool on) { log_effective_options_ = on; }

  // Parses, logs the effective options, runs the chosen body, maps its Status to an exit code.
  int Run(int argc, char** argv);

 private:
  std::string name_;
  CLI::App app_;
  std::function<Status()> main_body_;
  std::vector<std::pair<CLI::App*, std::function<Status()>>> subcommands_;
  bool verbose_ = false;
  bool log_effective_options_ = true;
  bool quiet_ = false;
};

}  // namespace navidrive::cli
