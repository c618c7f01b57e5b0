// The fuzz corpus through the built tools (NAVIDRIVE_BIN), as a user runs them: deterministic
// mutants (tests/fuzz/mutate.h) of every shard kind one run writes (clips, commands, reasons,
// actions, predictions, eval's per_clip metrics, driver-sft split's parts), of the nuScenes JSON
// tables, of the released JSON Lines records and of the paper's inference layout go to every
// tool that reads that input. Each run must exit 0 or 1 (never a signal, never 2: the command
// lines are well-formed); on exit 1 stderr names the mutated file; a failed run leaves no output
// under its final name (nor a temp beside it), and an output shard of a successful run passes
// `shard validate`. NAVIDRIVE_TOOL_FUZZ_MUTANTS sets the mutants per input and tool (default 6: one
// of each mutation, value ones first).
#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <span>

#include <fmt/core.h>

#include "fuzz/mutate.h"
#include "tool_run.h"

namespace navidrive::robustness {
namespace {

namespace fs = std::filesystem;

int Mutants() {
  const char* env = std::getenv("NAVIDRIVE_TOOL_FUZZ_MUTANTS");
  return env ? std::max(1, std::atoi(env)) : 6;
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void Spill(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

bool HasTemp(const fs::path& output) {
  const std::string prefix = "." + output.filename().string() + ".tmp-";
  std::error_code ec;
  for (fs::directory_iterator it(output.parent_path(), ec), end; !ec && it != end; it.increment(ec)) {
    if (it->path().filename().string().rfind(prefix, 0) == 0) return true;
  }
  return false;
}

// One run's inputs: a 2-scene synthetic dataroot and every shard and text the pipeline makes of it.
struct Seeds {
  std::string dir;
  std::string Path(const std::string& name) const { return dir + "/" + name; }
};

// Writes the seeds into `d` (ending in '/').
void WriteSeeds(const std::string& d) {
  const std::vector<std::pair<std::string, std::string>> steps = {
      {"nusc-synth", "-q --out " + d + "root --scenes 2 --images 0 --seed 3"},
      {"nusc-slice", "-q --dataroot " + d + "root --version v1.0-mini --out " + d + "clips.arrow"},
      {"command-labeler", "-q --clips " + d + "clips.arrow --out " + d + "commands.arrow"},
      {"navi-gen", "-q --clips " + d + "clips.arrow --commands " + d + "commands.arrow --out " + d + "reasons.arrow"},
      {"action-fit", "-q --clips " + d + "clips.arrow --out " + d + "actions.arrow"},
      {"action-fit", "-q integrate --actions " + d + "actions.arrow --clips " + d + "clips.arrow --out " + d +
                         "predictions.arrow"},
      {"nusc-slice", "-q export-navidrive --clips " + d + "clips.arrow --reasons " + d + "reasons.arrow --out " + d +
                         "records.jsonl"},
      {"eval-l2", "-q --clips " + d + "clips.arrow --predictions " + d + "predictions.arrow --bootstrap 10 "
                  "--no-figures --out " + d + "report"},
      {"driver-sft", "split -q " + d + "clips.arrow " + d + "commands.arrow --val-scenes 1 --seed 3 --out-dir " + d +
                         "split"},
  };
  for (const auto& [tool, args] : steps) {
    const ToolRun run = RunTool(tool, args);
    EXPECT_EQ(run.exit_code, 0) << tool << " " << args << ": " << run.err;
  }
  std::ofstream paper(d + "paper.jsonl");
  for (int i = 0; i < 6; ++i) {
    paper << "{\"token\": \"p" << i << "\", \"gt_waypoints\": [";
    for (int k = 0; k < 12; ++k) paper << (k ? "," : "") << "[" << 2.0 * (k + 1) << ", 0.25]";
    paper << "], \"pred_waypoints\": [[";
    for (int k = 0; k < 12; ++k) paper << (k ? "," : "") << "[" << 2.1 * (k + 1) << ", -0.5]";
    paper << "]]}\n";
  }
}

// ctest runs each test in a process of its own: the seeds are made once per build of the tools, in
// a directory keyed by the tools' sizes and times and made under a lock, and shared (read only).
std::string SeedsDir() {
  const char* env = std::getenv("NAVIDRIVE_BIN");
  const std::string bin = env ? env : "build/bin";
  std::string key = bin;
  for (const char* tool : {"nusc-synth", "nusc-slice", "command-labeler", "navi-gen", "action-fit", "eval-l2",
                           "driver-sft"}) {
    struct stat st {};
    ::stat((bin + "/" + tool).c_str(), &st);
    key += fmt::format(";{}:{}.{}", st.st_size, st.st_mtim.tv_sec, st.st_mtim.tv_nsec);
  }
  return (fs::temp_directory_path() / fmt::format("navidrive_tool_fuzz_seeds_{:016x}", std::hash<std::string>{}(key)))
      .string();
}

// The seeds of earlier builds, once they are an hour old (a run of another build may still read
// a younger one).
void RemoveOldSeeds(const std::string& keep) {
  std::error_code ec;
  const auto hour_ago = fs::file_time_type::clock::now() - std::chrono::hours(1);
  for (fs::directory_iterator it(fs::path(keep).parent_path(), ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.rfind("navidrive_tool_fuzz_seeds_", 0) != 0 || it->path() == fs::path(keep)) continue;
    if (fs::last_write_time(it->path(), ec) < hour_ago) fs::remove_all(it->path(), ec);
  }
}

const Seeds& MakeSeeds() {
  static Seeds* seeds = [] {
    auto* s = new Seeds{SeedsDir()};
    const int lock = ::open((s->dir + ".lock").c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
    ::flock(lock, LOCK_EX);
    if (!fs::exists(s->dir + "/complete")) {
      fs::remove_all(s->dir);
      fs::create_directories(s->dir);
      WriteSeeds(s->dir + "/");
      if (!::testing::Test::HasFailure()) std::ofstream(s->dir + "/complete") << "ok\n";
      RemoveOldSeeds(s->dir);
    }
    ::flock(lock, LOCK_UN);
    ::close(lock);
    return s;
  }();
  return *seeds;
}

// How one tool consumes one input: `$M` in args is the mutant's path, `$S/` the seeds' directory,
// `$O` the output (a file, or a directory when output_is_dir). An empty output: the tool writes
// nothing (the shard inspectors).
struct Consumer {
  std::string tool;
  std::string args;
  std::string output;  // "" or a name under the test directory
  bool output_is_dir = false;
};

std::string Expand(std::string s, const std::string& mutant, const std::string& seeds, const std::string& out) {
  for (const auto& [key, value] : {std::pair<std::string, std::string>{"$M", mutant}, {"$S/", seeds + "/"}, {"$O", out}}) {
    for (size_t p; (p = s.find(key)) != std::string::npos;) s.replace(p, key.size(), value);
  }
  return s;
}

std::vector<Consumer> ShardInspectors(const std::string& seed) {
  return {{"shard", "validate $M", ""},
          {"shard", "cat --format csv $M", ""},
          {"shard", "head -n 3 $M", ""},
          {"shard", "stats $M", ""},
          {"shard", "diff $S/" + seed + " $M", ""}};
}

// " score" of "-q score --clips ...", "" of "-q --clips ...".
std::string Subcommand(const std::string& args) {
  std::string rest = args.rfind("-q ", 0) == 0 ? args.substr(3) : args;
  const std::string first = rest.substr(0, rest.find(' '));
  return first.empty() || first[0] == '-' || first[0] == '$' ? "" : " " + first;
}

struct Tally {
  int runs = 0, ok = 0, refused = 0;
};

class ToolFuzz : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(std::string(std::getenv("NAVIDRIVE_BIN") ? std::getenv("NAVIDRIVE_BIN") : "build/bin") +
                    "/nusc-slice")) {
      GTEST_SKIP() << "the tools are not built";
    }
    seeds_ = &MakeSeeds();
    dir_ = TestDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  void TearDown() override {
    for (const auto& [tool, t] : tally_) {
      std::printf("  %-12s %-26s %3d mutants: %3d exit 0, %3d exit 1 naming the file\n", ::testing::UnitTest::GetInstance()->current_test_info()->name(), tool.c_str(),
                  t.runs, t.ok, t.refused);
    }
  }

  // `mutant_bytes` written at `mutant` goes to each consumer once. `names` is what a refusal must
  // name (the mutant's path, or for a dataroot the table's).
  void Feed(const std::string& mutant, const std::string& what, const std::vector<Consumer>& consumers,
            const std::string& names) {
    for (const Consumer& c : consumers) {
      const std::string out = c.output.empty() ? "" : dir_ + "/" + c.output;
      if (!out.empty()) fs::remove_all(out);
      const std::string args = Expand(c.args, mutant, seeds_->dir, out);
      const ToolRun run = RunTool(c.tool, args);
      Tally& t = tally_[c.tool + Subcommand(c.args)];
      ++t.runs;
      const std::string where = what + ": " + c.tool + " " + args;
      ASSERT_TRUE(run.exit_code == 0 || run.exit_code == 1) << where << ": exit " << run.exit_code << "\n" << run.err;
      if (run.exit_code == 1) {
        ++t.refused;
        EXPECT_NE(run.err.find(names), std::string::npos) << where << ": the error does not name " << names << "\n"
                                                           << run.err;
        if (!out.empty()) {
          EXPECT_FALSE(fs::exists(out)) << where << ": a failed run left " << out;
          EXPECT_FALSE(HasTemp(out)) << where << ": a failed run left a temp beside " << out;
        }
        continue;
      }
      ++t.ok;
      for (const std::string& shard : ShardsIn(out, c.output_is_dir)) {
        const ToolRun valid = RunTool("shard", "validate " + shard);
        EXPECT_EQ(valid.exit_code, 0) << where << ": its output does not validate: " << valid.err;
      }
    }
  }

  // The shards a successful run wrote: `out` itself, or those in the directory `out`.
  static std::vector<std::string> ShardsIn(const std::string& out, bool is_dir) {
    auto is_shard = [](const fs::path& p) { return p.extension() == ".arrow"; };
    if (out.empty()) return {};
    if (!is_dir) return is_shard(out) ? std::vector<std::string>{out} : std::vector<std::string>{};
    std::vector<std::string> shards;
    for (const auto& e : fs::directory_iterator(out)) {
      if (is_shard(e.path())) shards.push_back(e.path().string());
    }
    return shards;
  }

  // Mutants() mutants of the seed file `name` through `consumers`; `mutations` of mutate.h cycled.
  void FuzzFile(const std::string& name, const std::vector<Consumer>& consumers, std::span<const fuzz::Mutation> cycle) {
    const std::string bytes = Slurp(seeds_->Path(name));
    ASSERT_FALSE(bytes.empty()) << name;
    const fuzz::MutationSites sites(bytes);
    std::mt19937_64 rng(std::hash<std::string>{}(name));
    std::string flat = name;
    std::replace(flat.begin(), flat.end(), '/', '_');
    const std::string mutant = dir_ + "/mutant_" + flat;
    for (int i = 0; i < Mutants(); ++i) {
      const fuzz::Mutation m = cycle[i % cycle.size()];
      Spill(mutant, fuzz::Mutate(bytes, m, sites, rng));
      Feed(mutant, name + " (" + fuzz::MutationName(m) + ", #" + std::to_string(i) + ")", consumers, mutant);
      if (HasFatalFailure()) return;
    }
  }

  void FuzzShard(const std::string& name, std::vector<Consumer> consumers) {
    for (Consumer& c : ShardInspectors(name)) consumers.push_back(std::move(c));
    FuzzFile(name, consumers, fuzz::kShardCycle);
  }

  const Seeds* seeds_ = nullptr;
  std::string dir_;
  std::map<std::string, Tally> tally_;
};

TEST_F(ToolFuzz, Clips) {
  FuzzShard("clips.arrow",
            {{"command-labeler", "-q --clips $M --out $O", "o.arrow"},
             {"action-fit", "-q --clips $M --out $O", "o.arrow"},
             {"action-fit", "-q integrate --actions $S/actions.arrow --clips $M --out $O", "o.arrow"},
             {"navi-gen", "-q --clips $M --out $O", "o.arrow"},
             {"navi-gen", "-q --clips $M --backend replay --replay $S/records.jsonl --out $O", "o.arrow"},
             {"nusc-slice", "-q export-navidrive --clips $M --reasons $S/reasons.arrow --out $O", "o.jsonl"},
             {"eval-l2", "-q --clips $M --predictions $S/predictions.arrow --bootstrap 5 --no-figures --out $O", "rep",
              true},
             {"driver-sft", "-q score --clips $M --predictions $S/predictions.arrow --out $O", "o.json"},
             {"driver-sft", "-q export --clips $M --commands $S/commands.arrow --no-reason --out $O", "o.jsonl"},
             {"driver-sft", "split -q $M $S/commands.arrow --val-scenes 1 --out-dir $O", "sp", true}});
}

TEST_F(ToolFuzz, Commands) {
  FuzzShard("commands.arrow",
            {{"navi-gen", "-q --clips $S/clips.arrow --commands $M --out $O", "o.arrow"},
             {"navi-gen", "-q score --reasons $S/reasons.arrow --commands $M --json $O", "o.json"},
             {"eval-l2", "-q --clips $S/clips.arrow --predictions $S/predictions.arrow --commands $M --bootstrap 5 "
                         "--no-figures --out $O",
              "rep", true},
             {"driver-sft", "-q export --clips $S/clips.arrow --commands $M --no-reason --out $O", "o.jsonl"},
             {"driver-sft", "split -q $S/clips.arrow $M --val-scenes 1 --out-dir $O", "sp", true}});
}

TEST_F(ToolFuzz, Reasons) {
  FuzzShard("reasons.arrow",
            {{"navi-gen", "-q score --reasons $M --commands $S/commands.arrow --json $O", "o.json"},
             {"nusc-slice", "-q export-navidrive --clips $S/clips.arrow --reasons $M --out $O", "o.jsonl"},
             {"eval-l2", "-q --clips $S/clips.arrow --predictions $S/predictions.arrow --reasons $M --bootstrap 5 "
                         "--no-figures --out $O",
              "rep", true},
             {"driver-sft", "-q export --clips $S/clips.arrow --commands $S/commands.arrow --reasons $M --out $O",
              "o.jsonl"}});
}

TEST_F(ToolFuzz, Actions) {
  FuzzShard("actions.arrow",
            {{"action-fit", "-q integrate --actions $M --clips $S/clips.arrow --out $O", "o.arrow"},
             {"driver-sft", "-q export --clips $S/clips.arrow --commands $S/commands.arrow --actions $M --no-reason "
                             "--target actions --out $O",
              "o.jsonl"}});
}

TEST_F(ToolFuzz, Predictions) {
  FuzzShard("predictions.arrow",
            {{"eval-l2", "-q --clips $S/clips.arrow --predictions $M --bootstrap 5 --no-figures --out $O", "rep", true},
             {"driver-sft", "-q score --clips $S/clips.arrow --predictions $M --out $O", "o.json"}});
}

// eval-l2's per-clip metrics and driver-sft split's parts: only the shard tool reads them back.
TEST_F(ToolFuzz, PerClipMetricsAndSplitParts) {
  FuzzShard("report/per_clip.arrow", {});
  FuzzShard("split/val_clips.arrow", {{"command-labeler", "-q --clips $M --out $O", "o.arrow"}});
}

TEST_F(ToolFuzz, ReleasedRecordsAndPaperLayout) {
  FuzzFile("records.jsonl",
           {{"nusc-slice", "-q import-navidrive $M --out $O", "imp", true},
            {"navi-gen", "-q --clips $S/clips.arrow --backend replay --replay $M --out $O", "o.arrow"}},
           fuzz::kTextCycle);
  FuzzFile("paper.jsonl", {{"eval-l2", "-q import-paper $M --out $O", "o.arrow"}}, fuzz::kTextCycle);
}

// nusc-slice on a dataroot with one table mutated: a refusal names the table (as "ego_pose.json").
TEST_F(ToolFuzz, NuscenesTables) {
  const std::string root = dir_ + "/root";
  for (const char* table : {"scene", "sample", "sample_data", "ego_pose", "calibrated_sensor", "sample_annotation",
                            "log"}) {
    const std::string rel = std::string("v1.0-mini/") + table + ".json";
    const std::string bytes = Slurp(seeds_->Path("root/" + rel));
    ASSERT_FALSE(bytes.empty()) << rel;
    const fuzz::MutationSites sites(bytes);
    std::mt19937_64 rng(std::hash<std::string>{}(table));
    for (int i = 0; i < Mutants(); ++i) {
      fs::remove_all(root);
      fs::copy(seeds_->Path("root"), root, fs::copy_options::recursive);
      const fuzz::Mutation m = fuzz::kTextCycle[i % std::size(fuzz::kTextCycle)];
      Spill(root + "/" + rel, fuzz::Mutate(bytes, m, sites, rng));
      Feed(root + "/" + rel, rel + " (" + fuzz::MutationName(m) + ", #" + std::to_string(i) + ")",
           {{"nusc-slice", "-q --dataroot " + root + " --version v1.0-mini --out $O", "o.arrow"}},
           std::string(table) + ".json");
      if (HasFatalFailure()) return;
    }
  }
}

// ---- what the corpus found, each as one hand-made input (each failed before its fix) ----

// The seed shard `name` with every occurrence of `from` replaced by `to` (same length), at `path`.
std::string Edited(const Seeds& seeds, const std::string& name, const std::string& from, const std::string& to,
                   const std::string& path) {
  std::string bytes = Slurp(seeds.Path(name));
  for (size_t p = 0; (p = bytes.find(from, p)) != std::string::npos; p += to.size()) bytes.replace(p, from.size(), to);
  Spill(path, bytes);
  return path;
}

// NaN actions integrated to NaN waypoints in a shard that said nothing of it.
TEST_F(ToolFuzz, IntegrateWritesNoNanTrajectory) {
  std::string bytes = Slurp(seeds_->Path("actions.arrow"));
  const double nan = std::nan("");
  for (size_t p : fuzz::MutationSites(bytes).doubles) std::memcpy(&bytes[p], &nan, 8);
  Spill(dir_ + "/nan_actions.arrow", bytes);
  const ToolRun run = RunTool("action-fit", "integrate --actions " + dir_ + "/nan_actions.arrow --clips " +
                                                seeds_->Path("clips.arrow") + " --out " + dir_ + "/p.arrow");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.err.find("not finite or beyond"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("(token "), std::string::npos) << run.err;
  const ToolRun valid = RunTool("shard", "validate " + dir_ + "/p.arrow");
  EXPECT_EQ(valid.exit_code, 0) << valid.err;
}

// A failed split left train_clips.arrow and val_clips.arrow behind; so could a killed one.
TEST_F(ToolFuzz, FailedSplitLeavesNothing) {
  // A reasons shard of half the clips: not row-aligned with them (shard cat of one file twice, the
  // way this was made before, is refused now).
  const ToolRun half = RunTool("navi-gen", "-q --clips " + seeds_->Path("clips.arrow") + " --shard 0/2 --out " + dir_ +
                                               "/half.arrow");
  ASSERT_EQ(half.exit_code, 0) << half.err;
  const ToolRun run = RunTool("driver-sft", "split " + seeds_->Path("clips.arrow") + " " + dir_ +
                                                "/half.arrow --val-scenes 1 --out-dir " + dir_ + "/sp");
  EXPECT_EQ(run.exit_code, 1) << run.err;
  EXPECT_NE(run.err.find(dir_ + "/half.arrow"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(dir_ + "/sp"));
  EXPECT_FALSE(HasTemp(dir_ + "/sp"));
}

// driver-sft split copied an invalid UTF-8 command into both parts.
TEST_F(ToolFuzz, SplitRefusesInvalidUtf8) {
  const std::string bad = Edited(*seeds_, "commands.arrow", "Keep_Straight", "\xff" "eep_Straight", dir_ + "/bad.arrow");
  const ToolRun run = RunTool("driver-sft", "split " + seeds_->Path("clips.arrow") + " " + bad +
                                                " --val-scenes 1 --out-dir " + dir_ + "/sp");
  EXPECT_EQ(run.exit_code, 1) << run.err;
  EXPECT_NE(run.err.find("not valid UTF-8"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(dir_ + "/sp"));
}

// A NUL in a token cut the error line short, before the name of the file it is in.
TEST_F(ToolFuzz, NulInATokenKeepsTheFileInTheMessage) {
  const std::string head = RunTool("shard", "head -n 1 " + seeds_->Path("commands.arrow")).out;
  const size_t at = head.find("\"token\":\"");
  ASSERT_NE(at, std::string::npos) << head;
  const std::string token = head.substr(at + 9, 32);
  const std::string cut = token.substr(0, 4) + std::string(1, '\0') + token.substr(5);
  const std::string bad = Edited(*seeds_, "commands.arrow", token, cut, dir_ + "/nul.arrow");
  const ToolRun run = RunTool("navi-gen", "--clips " + seeds_->Path("clips.arrow") + " --commands " + bad + " --out " +
                                              dir_ + "/r.arrow");
  EXPECT_EQ(run.exit_code, 1) << run.err;
  EXPECT_NE(run.err.find(bad), std::string::npos) << run.err;
  EXPECT_NE(run.err.find(token.substr(0, 4) + "\\x00" + token.substr(5)), std::string::npos) << run.err;
}

// A truncated --actions shard: the message was freed memory (NAVI_RETURN_IF_ERROR kept a reference into
// a temporary Result; a release build printed bytes like "W\xef\xbf\xbd'" some of the time).
TEST_F(ToolFuzz, TruncatedActionsAreNamed) {
  const std::string bytes = Slurp(seeds_->Path("actions.arrow"));
  Spill(dir_ + "/truncated_actions.arrow", bytes.substr(0, bytes.size() / 2));
  const ToolRun run = RunTool("driver-sft", "export --clips " + seeds_->Path("clips.arrow") + " --commands " +
                                                seeds_->Path("commands.arrow") + " --actions " + dir_ +
                                                "/truncated_actions.arrow --no-reason --target actions --out " + dir_ +
                                                "/e.jsonl");
  EXPECT_EQ(run.exit_code, 1) << run.err;
  EXPECT_NE(run.err.find(dir_ + "/truncated_actions.arrow: no ARROW1 magic at the end"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(dir_ + "/e.jsonl"));
}

}  // namespace
}  // namespace navidrive::robustness
