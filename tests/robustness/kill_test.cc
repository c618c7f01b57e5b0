// Kill tests through the built tools (NAVIDRIVE_BIN): each tool that writes a file or a directory
// is SIGKILLed at several offsets, taken as fractions of one measured run of the same command so
// that they fall inside the run on an idle machine as on a loaded one. After every kill the output
// is absent or byte for byte the complete one (the tools are deterministic, so "complete" is "as
// the measured run wrote it"); a rerun succeeds, writes the same bytes, and removes the temps the
// killed runs left; the inputs keep their bytes throughout. Half of the kills start from an earlier
// complete output, which must then survive whole. driver-sft train, whose model directory is
// built in place, must carry INCOMPLETE until model.pt is written, and predict must refuse it.
// NAVIDRIVE_KILL_OFFSETS sets the number of offsets per tool (default 4).
#include <gtest/gtest.h>

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <utility>
#include <thread>

extern char** environ;

namespace navidrive::robustness {
namespace {

namespace fs = std::filesystem;

std::string Bin(const std::string& tool) {
  const char* bin = std::getenv("NAVIDRIVE_BIN");
  return std::string(bin ? bin : NAVIDRIVE_BINARY_DIR "/bin") + "/" + tool;
}

int Offsets() {
  const char* env = std::getenv("NAVIDRIVE_KILL_OFFSETS");
  return env ? std::max(2, std::atoi(env)) : 4;
}

std::string Slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Relative path -> content hash of every regular file under `path` (or of `path` itself); empty
// when it does not exist.
std::map<std::string, size_t> Fingerprint(const fs::path& path) {
  std::map<std::string, size_t> out;
  std::error_code ec;
  if (fs::is_regular_file(path, ec)) {
    out["."] = std::hash<std::string>{}(Slurp(path));
  } else if (fs::is_directory(path, ec)) {
    for (const auto& e : fs::recursive_directory_iterator(path)) {
      if (e.is_regular_file()) out[fs::relative(e.path(), path).string()] = std::hash<std::string>{}(Slurp(e.path()));
    }
  }
  return out;
}

// `command` through /bin/sh (exec'd, so the pid is the tool's), stdout and stderr dropped; with
// seconds > 0 it is SIGKILLed after that long. Returns the wait status.
int RunFor(const std::string& command, double seconds) {
  const std::string line = "exec " + command + " > /dev/null 2>&1";
  const char* argv[] = {"/bin/sh", "-c", line.c_str(), nullptr};
  pid_t pid = 0;
  if (posix_spawn(&pid, "/bin/sh", nullptr, nullptr, const_cast<char**>(argv), environ) != 0) return -1;
  if (seconds > 0) {
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    ::kill(pid, SIGKILL);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return status;
}

bool Succeeded(int status) { return WIFEXITED(status) && WEXITSTATUS(status) == 0; }

// The `.NAME.tmp-PID...` temps beside `output` and, for a directory, inside it.
std::vector<std::string> Temps(const fs::path& output) {
  std::vector<std::string> out;
  const std::string prefix = "." + output.filename().string() + ".tmp-";
  std::error_code ec;
  for (fs::directory_iterator it(output.parent_path().empty() ? "." : output.parent_path(), ec), end;
       !ec && it != end; it.increment(ec)) {
    if (it->path().filename().string().rfind(prefix, 0) == 0) out.push_back(it->path().string());
  }
  if (fs::is_directory(output, ec)) {
    for (const auto& e : fs::recursive_directory_iterator(output)) {
      if (e.path().filename().string().find(".tmp-") != std::string::npos) out.push_back(e.path().string());
    }
  }
  return out;
}

// The inputs every case reads, made once per test: a 12-scene synthetic dataroot and the shards of one run.
class KillTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(
        (fs::temp_directory_path() / ("navidrive_kill_" + std::to_string(::getpid()))).string());
    fs::remove_all(*dir_);
    fs::create_directories(*dir_ + "/in");
    const std::string in = *dir_ + "/in/";
    const std::vector<std::string> steps = {
        Bin("nusc-synth") + " -q --out " + in + "root --scenes 12 --images 0 --seed 7",
        Bin("nusc-slice") + " -q --dataroot " + in + "root --version v1.0-mini --out " + in + "clips.arrow",
        Bin("command-labeler") + " -q --clips " + in + "clips.arrow --out " + in + "commands.arrow",
        Bin("navi-gen") + " -q --clips " + in + "clips.arrow --out " + in + "reasons.arrow",
        // two parts of one run, for shard cat (which refuses a file given twice)
        Bin("navi-gen") + " -q --clips " + in + "clips.arrow --shard 0/2 --out " + in + "reasons_0.arrow",
        Bin("navi-gen") + " -q --clips " + in + "clips.arrow --shard 1/2 --out " + in + "reasons_1.arrow",
        Bin("action-fit") + " -q --clips " + in + "clips.arrow --out " + in + "actions.arrow",
        Bin("action-fit") + " -q integrate --actions " + in + "actions.arrow --clips " + in + "clips.arrow --out " +
            in + "predictions.arrow",
        Bin("nusc-slice") + " -q export-navidrive --clips " + in + "clips.arrow --reasons " + in +
            "reasons.arrow --out " + in + "records.jsonl",
    };
    for (const std::string& s : steps) {
      const int rc = std::system((s + " > /dev/null 2> " + in + "step.err").c_str());
      if (rc != 0) {
        *setup_error_ = "input step failed (status " + std::to_string(rc) + "): " + s + ": " + Slurp(in + "step.err");
        return;
      }
    }
    WritePaperJsonl(in + "paper.jsonl", 2000);
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  void SetUp() override {
    if (!fs::exists(Bin("nusc-synth"))) GTEST_SKIP() << Bin("nusc-synth") << " is not built";
    ASSERT_TRUE(setup_error_->empty()) << *setup_error_;
    out_ = *dir_ + "/out_" + ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(out_);
    fs::create_directories(out_);
  }

  // The NaviDriveVLM code's inference layout: per line a token, the truth and 6 candidates.
  static void WritePaperJsonl(const std::string& path, int lines) {
    std::ofstream f(path);
    for (int i = 0; i < lines; ++i) {
      std::string gt = "[", pred = "[";
      for (int k = 0; k < 12; ++k) gt += (k ? "," : "") + ("[" + std::to_string(2.0 * (k + 1)) + ",0.0]");
      gt += "]";
      for (int c = 0; c < 6; ++c) pred += (c ? "," : "") + gt;
      pred += "]";
      f << "{\"token\": \"p" << i << "\", \"gt_waypoints\": " << gt << ", \"pred_waypoints\": " << pred << "}\n";
    }
  }

  static std::string In(const std::string& name) { return *dir_ + "/in/" + name; }

  static std::string* dir_;
  static std::string* setup_error_;
  std::string out_;
};

std::string* KillTest::dir_ = nullptr;
std::string* KillTest::setup_error_ = new std::string;

struct KillCase {
  std::string command;               // the whole command line
  std::vector<std::string> outputs;  // files or directories it writes
};

struct KillTally {
  int offsets = 0, killed = 0, absent = 0, whole = 0, stale_temps = 0;
};

// Every output absent, or every output as `reference` holds it (a set of outputs is all or none
// per file: each is checked on its own).
::testing::AssertionResult AbsentOrWhole(const KillCase& c, const std::vector<std::map<std::string, size_t>>& reference,
                                         KillTally* tally) {
  for (size_t i = 0; i < c.outputs.size(); ++i) {
    const auto now = Fingerprint(c.outputs[i]);
    if (now.empty()) {
      ++tally->absent;
      continue;
    }
    if (now != reference[i]) {
      return ::testing::AssertionFailure() << c.outputs[i] << " is there but not the complete output (" << now.size()
                                           << " of " << reference[i].size() << " files, or other bytes)";
    }
    ++tally->whole;
  }
  return ::testing::AssertionSuccess();
}

void RemoveOutputs(const KillCase& c) {
  for (const std::string& o : c.outputs) fs::remove_all(o);
}

bool AllPresent(const KillCase& c) {
  for (const std::string& o : c.outputs) {
    if (!fs::exists(o)) return false;
  }
  return true;
}

// One kill at `t` s, from no output or from the complete `reference` one.
void KillOnce(const KillCase& c, double t, bool with_earlier, const std::vector<std::map<std::string, size_t>>& reference,
              KillTally* tally) {
  if (!with_earlier) RemoveOutputs(c);
  if (with_earlier && !AllPresent(c)) {
    EXPECT_TRUE(Succeeded(RunFor(c.command, 0)));
  }
  const int status = RunFor(c.command, t);
  ++tally->offsets;
  tally->killed += WIFSIGNALED(status);
  EXPECT_TRUE(AbsentOrWhole(c, reference, tally)) << "killed at " << t << " s: " << c.command;
  if (with_earlier) {
    for (size_t i = 0; i < c.outputs.size(); ++i) {
      EXPECT_EQ(Fingerprint(c.outputs[i]), reference[i]) << "the earlier " << c.outputs[i] << " was lost";
    }
  }
  for (const std::string& o : c.outputs) tally->stale_temps += static_cast<int>(Temps(o).size());
}

// The protocol of the file comment, for a deterministic tool: every offset from no output, every
// other one again over the earlier complete output.
KillTally RunKillCase(const KillCase& c, const std::vector<std::string>& inputs) {
  KillTally tally;
  std::vector<std::map<std::string, size_t>> input_prints;
  for (const std::string& in : inputs) input_prints.push_back(Fingerprint(in));
  // The shorter of two whole runs: the first one, with cold caches, can take twice as long as the
  // killed ones, whose late offsets would then fall after their end.
  double run_s = 0;
  for (int i = 0; i < 2; ++i) {
    RemoveOutputs(c);
    const auto start = std::chrono::steady_clock::now();
    EXPECT_TRUE(Succeeded(RunFor(c.command, 0))) << c.command;
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    run_s = i == 0 ? s : std::min(run_s, s);
  }
  std::vector<std::map<std::string, size_t>> reference;
  for (const std::string& o : c.outputs) reference.push_back(Fingerprint(o));
  const int n = Offsets();
  for (int k = 0; k < n; ++k) {
    const double t = run_s * (k + 0.5) / n;
    KillOnce(c, t, false, reference, &tally);
    if (k % 2 == 1) KillOnce(c, t, true, reference, &tally);
  }
  EXPECT_GE(tally.killed, tally.offsets / 2) << "the runs ended before the kills (" << run_s << " s): make them longer";
  EXPECT_TRUE(Succeeded(RunFor(c.command, 0))) << "rerun after the kills: " << c.command;
  for (size_t i = 0; i < c.outputs.size(); ++i) {
    EXPECT_EQ(Fingerprint(c.outputs[i]), reference[i]) << c.outputs[i] << " differs after the rerun";
    EXPECT_TRUE(Temps(c.outputs[i]).empty()) << "temps of killed runs are left beside " << c.outputs[i] << ": "
                                             << Temps(c.outputs[i]).front();
  }
  for (size_t i = 0; i < inputs.size(); ++i) {
    EXPECT_EQ(Fingerprint(inputs[i]), input_prints[i]) << inputs[i] << " was changed";
  }
  std::printf("%d kills (%d mid-run, run %.2f s): output absent %d, whole %d; %d temps left for the rerun\n",
              tally.offsets, tally.killed, run_s, tally.absent, tally.whole, tally.stale_temps);
  return tally;
}

// ---- directory writers ----

TEST_F(KillTest, SplitOutDirIsAbsentOrWhole) {
  std::string shards = In("clips.arrow");
  for (const char* kind : {"commands", "reasons", "actions", "predictions"}) shards += " " + In(std::string(kind) + ".arrow");
  const KillCase c{Bin("driver-sft") + " split -q " + shards + " --val-scenes 3 --out-dir " + out_ + "/split",
                   {out_ + "/split"}};
  RunKillCase(c, {In("clips.arrow"), In("commands.arrow"), In("predictions.arrow")});
  EXPECT_EQ(Fingerprint(out_ + "/split").size(), 10u);
}

TEST_F(KillTest, ImportNavidriveOutDirIsAbsentOrWhole) {
  const KillCase c{Bin("nusc-slice") + " -q import-navidrive " + In("records.jsonl") + " --out " + out_ + "/imported",
                   {out_ + "/imported"}};
  RunKillCase(c, {In("records.jsonl")});
  EXPECT_EQ(Fingerprint(out_ + "/imported").size(), 4u);
}

TEST_F(KillTest, SynthDatarootIsAbsentOrWhole) {
  const KillCase c{Bin("nusc-synth") + " -q --overwrite --out " + out_ + "/root --scenes 15 --images 0 --seed 2",
                   {out_ + "/root"}};
  RunKillCase(c, {});
}

// Built in place (its checkpoints are resumed from), the model directory is marked INCOMPLETE from
// the first file on until model.pt is written; predict refuses it while the marker is there.
::testing::AssertionResult ModelDirAbsentOrMarked(const std::string& model, const std::string& predict, int* marked) {
  if (!fs::exists(model)) return ::testing::AssertionSuccess();
  const bool has_model = fs::exists(model + "/model.pt"), has_marker = fs::exists(model + "/INCOMPLETE");
  if (has_model && !has_marker) return ::testing::AssertionSuccess();
  if (!has_marker) return ::testing::AssertionFailure() << model << " has no model.pt and no INCOMPLETE marker";
  ++*marked;
  const std::string err = model + "/../predict.err";
  const int rc = std::system((predict + " 2> " + err).c_str());
  if (!WIFEXITED(rc) || WEXITSTATUS(rc) != 1) return ::testing::AssertionFailure() << "predict on it: status " << rc;
  if (Slurp(err).find("incomplete model directory") == std::string::npos) {
    return ::testing::AssertionFailure() << "predict's error: " << Slurp(err);
  }
  return ::testing::AssertionSuccess();
}

// Runs `command` to its end; returns when `dir` appeared and when it ended (s), or {0, 0} when it failed.
std::pair<double, double> MeasureUntilDirectory(const std::string& command, const std::string& dir) {
  const std::string line = "exec " + command + " > /dev/null 2>&1";
  const char* argv[] = {"/bin/sh", "-c", line.c_str(), nullptr};
  pid_t pid = 0;
  const auto start = std::chrono::steady_clock::now();
  if (posix_spawn(&pid, "/bin/sh", nullptr, nullptr, const_cast<char**>(argv), environ) != 0) return {0, 0};
  auto since = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
  double dir_s = -1;
  int status = 0;
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    if (dir_s < 0 && fs::exists(dir)) dir_s = since();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const double end_s = since();
  if (!Succeeded(status)) return {0, 0};
  return {dir_s < 0 ? 0 : dir_s, end_s};
}

// Runs `command`, and `delay` seconds after `dir` appears kills it (if it still runs); its status.
// Timed from the directory, not from the start, so that a run slower or faster than the measured
// one (loading takes most of a short run, and load on the machine moves it) is still killed
// between its first file and its end.
int KillAfterDirectory(const std::string& command, const std::string& dir, double delay) {
  const std::string line = "exec " + command + " > /dev/null 2>&1";
  const char* argv[] = {"/bin/sh", "-c", line.c_str(), nullptr};
  pid_t pid = 0;
  if (posix_spawn(&pid, "/bin/sh", nullptr, nullptr, const_cast<char**>(argv), environ) != 0) return -1;
  int status = 0;
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    if (fs::exists(dir)) {
      std::this_thread::sleep_for(std::chrono::duration<double>(delay));
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      return status;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return status;
}

TEST_F(KillTest, TrainModelDirIsMarkedUntilModelPtIsWritten) {
  const std::string small = out_ + "/small";
  ASSERT_TRUE(Succeeded(RunFor(Bin("nusc-synth") + " -q --out " + small + " --scenes 2 --images 0 --seed 4", 0)));
  ASSERT_TRUE(Succeeded(RunFor(Bin("nusc-slice") + " -q --dataroot " + small + " --version v1.0-mini --out " + out_ +
                                   "/c.arrow", 0)));
  ASSERT_TRUE(Succeeded(RunFor(Bin("command-labeler") + " -q --clips " + out_ + "/c.arrow --out " + out_ + "/k.arrow", 0)));
  const std::string model = out_ + "/model";
  const std::string train = Bin("driver-sft") + " train -q --clips " + out_ + "/c.arrow --commands " + out_ +
                            "/k.arrow --no-reason --preset tiny --epochs 2 --threads 1 --out " + model;
  const std::string predict = Bin("driver-sft") + " predict -q --model " + model + " --clips " + out_ +
                              "/c.arrow --commands " + out_ + "/k.arrow --k 1 --threads 1 --out " + out_ + "/p.arrow";
  const auto inputs = Fingerprint(out_ + "/c.arrow");
  // Most of a short run is loading: the kills go between the directory's first appearance and the
  // end of the measured run, where the marker has work to do.
  const auto [dir_s, run_s] = MeasureUntilDirectory(train, model);
  ASSERT_GT(run_s, 0) << "the measured train failed";
  int killed = 0, marked = 0;
  const int n = Offsets();
  // The kills fall in the first half of the measured span from the directory to the end.
  for (int k = 0; k < n; ++k) {
    fs::remove_all(model);
    const double delay = 0.5 * (run_s - dir_s) * k / n;
    killed += WIFSIGNALED(KillAfterDirectory(train, model, delay));
    EXPECT_TRUE(ModelDirAbsentOrMarked(model, predict, &marked))
        << "killed " << delay << " s after the directory (at " << dir_s << " s of " << run_s << " s)";
  }
  EXPECT_GE(killed, n / 2) << "the runs ended before the kills (directory at " << dir_s << " s of " << run_s << " s)";
  EXPECT_GT(marked, 0) << "no kill fell between the first file and model.pt";
  // A rerun over a killed run's directory (--overwrite: it holds that run's files) trains the model
  // whole, and predict reads it.
  ASSERT_TRUE(Succeeded(RunFor(train + " --overwrite", 0)));
  EXPECT_FALSE(fs::exists(model + "/INCOMPLETE"));
  EXPECT_TRUE(Succeeded(RunFor(predict, 0)));
  for (const auto& e : fs::recursive_directory_iterator(model)) {
    const std::string name = e.path().filename().string();
    EXPECT_TRUE(name.find(".tmp") == std::string::npos) << "a killed run's temp is left: " << e.path();
  }
  EXPECT_EQ(Fingerprint(out_ + "/c.arrow"), inputs);
  std::printf("%d kills (%d mid-run, run %.2f s, directory from %.2f s): %d left a directory marked INCOMPLETE, "
              "refused by predict\n", n, killed, run_s, dir_s, marked);
}

// ---- single-file writers ----

struct FileWriter {
  const char* name;
  std::function<KillCase(const std::string& out, const std::function<std::string(const std::string&)>& in)> make;
  std::vector<std::string> inputs;
};

const std::vector<FileWriter>& FileWriters() {
  using In = std::function<std::string(const std::string&)>;
  static const std::vector<FileWriter> writers = {
      {"nusc_slice",
       [](const std::string& o, const In& in) {
         return KillCase{Bin("nusc-slice") + " -q --dataroot " + in("root") + " --version v1.0-mini --out " + o +
                             "/clips.arrow --navidrive-jsonl " + o + "/records.jsonl",
                         {o + "/clips.arrow", o + "/records.jsonl"}};
       },
       {"root"}},
      {"export_navidrive",
       [](const std::string& o, const In& in) {
         return KillCase{Bin("nusc-slice") + " -q export-navidrive --clips " + in("clips.arrow") + " --reasons " +
                             in("reasons.arrow") + " --out " + o + "/x.jsonl",
                         {o + "/x.jsonl"}};
       },
       {"clips.arrow", "reasons.arrow"}},
      {"command_labeler",
       [](const std::string& o, const In& in) {
         return KillCase{Bin("command-labeler") + " -q --clips " + in("clips.arrow") + " --out " + o + "/c.arrow",
                         {o + "/c.arrow"}};
       },
       {"clips.arrow"}},
      {"navi_gen_grounded",
       [](const std::string& o, const In& in) {
         return KillCase{Bin("navi-gen") + " -q --clips " + in("clips.arrow") + " --commands " + in("commands.arrow") +
                             " --out " + o + "/r.arrow",
                         {o + "/r.arrow"}};
       },
       {"clips.arrow", "commands.arrow"}},
      {"navi_gen_replay",
       [](const std::string& o, const In& in) {
         return KillCase{Bin("navi-gen") + " -q --clips " + in("clips.arrow") + " --backend replay --replay " +
                             in("records.jsonl") + " --out " + o + "/r.arrow",
                         {o + "/r.arrow"}};
       },
       {"clips.arrow", "records.jsonl"}},
      {"navi_gen_score",
       [](const std::string& o, const In& in) {
         return KillCase{Bin("navi-gen") + " -q score --reasons " + in("reasons.arrow") + " --commands " +
                             in("commands.arrow") + " --json " + o + "/score.json",
                         {o + "/score.json"}};
       },
       {"reasons.arrow", "commands.arrow"}},
      {"action_fit",
       [](const std::string& o, const In& in) {
         return KillCase{Bin("action-fit") + " -q --clips " + in("clips.arrow") + " --out " + o + "/a.arrow",
                         {o + "/a.arrow"}};
       },
       {"clips.arrow"}},
      {"action_fit_integrate",
       [](const std::string& o, const In& in) {
         return KillCase{Bin("action-fit") + " -q integrate --actions " + in("actions.arrow") + " --clips " +
                             in("clips.arrow") + " --out " + o + "/p.arrow",
                         {o + "/p.arrow"}};
       },
       {"actions.arrow", "clips.arrow"}},
      {"driver_sft_export",
       [](const std::string& o, const In& in) {
         return KillCase{Bin("driver-sft") + " -q export --clips " + in("clips.arrow") + " --commands " +
                             in("commands.arrow") + " --reasons " + in("reasons.arrow") + " --out " + o + "/e.jsonl",
                         {o + "/e.jsonl"}};
       },
       {"clips.arrow", "commands.arrow", "reasons.arrow"}},
      {"driver_sft_score",
       [](const std::string& o, const In& in) {
         return KillCase{Bin("driver-sft") + " -q score --clips " + in("clips.arrow") + " --predictions " +
                             in("predictions.arrow") + " --out " + o + "/s.json",
                         {o + "/s.json"}};
       },
       {"clips.arrow", "predictions.arrow"}},
      {"eval_import_paper",
       [](const std::string& o, const In& in) {
         return KillCase{Bin("eval-l2") + " -q import-paper " + in("paper.jsonl") + " --out " + o +
                             "/p.arrow --clips-out " + o + "/c.arrow",
                         {o + "/p.arrow", o + "/c.arrow"}};
       },
       {"paper.jsonl"}},
      {"shard_cat_out",
       [](const std::string& o, const In& in) {
         return KillCase{Bin("shard") + " cat --out " + o + "/cat.arrow --compression zstd " + in("reasons_0.arrow") +
                             " " + in("reasons_1.arrow"),
                         {o + "/cat.arrow"}};
       },
       {"reasons_0.arrow", "reasons_1.arrow"}},
  };
  return writers;
}

// One test for all of them, so that the inputs are made once.
TEST_F(KillTest, EverySingleFileOutputIsAbsentOrWhole) {
  for (const FileWriter& w : FileWriters()) {
    SCOPED_TRACE(w.name);
    const std::string out = out_ + "/" + w.name;
    fs::create_directories(out);
    std::vector<std::string> inputs;
    for (const std::string& i : w.inputs) inputs.push_back(In(i));
    std::printf("%-22s ", w.name);
    RunKillCase(w.make(out, [](const std::string& name) { return In(name); }), inputs);
  }
}

}  // namespace
}  // namespace navidrive::robustness
