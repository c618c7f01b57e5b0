// Hostile inputs to eval-l2 and driver-sft score, through the command-line tools as a user runs
// them (NAVIDRIVE_BIN picks the build, so each case can be replayed on an older one): values
// beyond a physical bound, a commands shard of another run, two shards of one name, and a report
// directory that must appear whole or not at all, also when the tool is killed.
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <regex>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "shard/declared.h"
#include "shard/writer.h"
#include "test_clips.h"
#include "util/file.h"

extern char** environ;

namespace navidrive::eval {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::Ramp;
using testing::Straight;
using testing::TestClip;
using testing::TestPrediction;

std::string Tool(const std::string& name) {
  const char* bin = std::getenv("NAVIDRIVE_BIN");
  return std::string(bin ? bin : NAVIDRIVE_BINARY_DIR "/bin") + "/" + name;
}

// Runs `command` with sh; stderr goes to `err_path` when given. Returns the exit code.
int Shell(const std::string& command, const std::string& err_path = "/dev/null") {
  const int rc = std::system((command + " 2> " + err_path).c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : 128 + WTERMSIG(rc);
}

std::string Read(const std::string& path) {
  auto s = ReadFileToString(path);
  return s.ok() ? *s : std::string();
}


Status WriteCommands(const std::string& path, const std::vector<std::pair<std::string, std::string>>& rows) {
  NAVI_ASSIGN_OR_RETURN(const shard::DeclaredSchema* d, shard::FindDeclaredSchema("commands"));
  NAVI_ASSIGN_OR_RETURN(auto w, shard::ShardWriter::Open(path, d->ToSchema()));
  for (const auto& [t, c] : rows) {
    NAVI_RETURN_IF_ERROR(w->column<shard::StringBuilder>("token").Append(t));
    NAVI_RETURN_IF_ERROR(w->column<shard::StringBuilder>("command").Append(c));
    NAVI_RETURN_IF_ERROR(w->EndRows(1));
  }
  return w->Finish();
}

// Names in `dir` that start with `prefix`.
std::vector<std::string> Entries(const std::string& dir, const std::string& prefix) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(prefix, 0) == 0) out.push_back(name);
  }
  return out;
}

class RobustnessTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(Tool("eval-l2"))) GTEST_SKIP() << Tool("eval-l2") << " is not built";
    dir_ = testing::TempDir("eval_robustness");
    // Four clips straight at 2 m/s, ego speed 2 m/s (cv exact).
    std::vector<TestClip> clips;
    for (const char* t : {"a", "b", "c", "d"}) {
      TestClip c;
      c.token = t;
      c.gt = Straight(2.0);
      c.speed = 2.0;
      clips.push_back(c);
    }
    ASSERT_TRUE(testing::WriteTestClips(dir_ + "/clips.arrow", clips).ok());
    ASSERT_TRUE(testing::WriteTestPredictions(dir_ + "/model.arrow", {{"a", {Ramp(0.1)}}, {"b", {Ramp(0.2)}},
                                                                       {"c", {Ramp(0.3)}}, {"d", {Ramp(0.4)}}})
                    .ok());
  }
  std::string Base() const {
    return Tool("eval-l2") + " -q --clips " + dir_ + "/clips.arrow --bootstrap 20 --no-figures";
  }
  std::string dir_;
};

// Issue 18.5: a waypoint at 1e300 m overflowed the sums (ADE null, n counted it) in eval-l2 and
// scored 2.8e299 m in driver-sft score. The row is excluded with its reason; the three others
// (s = 0.2, 0.3, 0.4: mean 0.3) give ADE 1.95 m and L2 at 6 s 3.6 m in both tools.
TEST_F(RobustnessTest, AbsurdWaypointIsExcludedWithItsReason) {
  std::vector<double> absurd = Ramp(0.1);
  absurd[2 * 3] = 1e300;
  ASSERT_TRUE(testing::WriteTestPredictions(dir_ + "/big.arrow", {{"a", {absurd}}, {"b", {Ramp(0.2)}},
                                                                   {"c", {Ramp(0.3)}}, {"d", {Ramp(0.4)}}})
                  .ok());
  const std::string out = dir_ + "/r5";
  ASSERT_EQ(Shell(Base() + " --predictions " + dir_ + "/big.arrow --out " + out), 0);
  const json m = json::parse(Read(out + "/metrics.json"));
  EXPECT_EQ(m["big"]["n"], 3);
  ASSERT_TRUE(m["big"]["ade"].is_number());
  EXPECT_NEAR(m["big"]["ade"].get<double>(), 1.95, 1e-6);
  EXPECT_NEAR(m["big"]["at_time"]["l2_6s"].get<double>(), 3.6, 1e-6);
  const json r = json::parse(Read(out + "/report.json"));
  const json& bad = r["inputs"]["predictions"]["big"]["bad_input"];
  EXPECT_EQ(bad["rows_excluded"], 1);
  EXPECT_EQ(bad["excluded_by_reason"]["implausible_value"], 1);
  ASSERT_FALSE(bad["examples"].empty());
  EXPECT_NE(bad["examples"][0].get<std::string>().find("a: implausible_value"), std::string::npos);
  EXPECT_NE(Read(out + "/report.md").find("| big | 4 | 3 | 1 | implausible_value: 1 |"), std::string::npos);

  if (!fs::exists(Tool("driver-sft"))) GTEST_SKIP() << Tool("driver-sft") << " is not built";
  ASSERT_EQ(Shell(Tool("driver-sft") + " -q score --clips " + dir_ + "/clips.arrow --predictions " + dir_ +
                "/big.arrow > " + dir_ + "/score.json"),
            0);
  const json s = json::parse(Read(dir_ + "/score.json"));
  EXPECT_EQ(s["single"]["n"], 3);
  EXPECT_NEAR(s["single"]["ade"].get<double>(), 1.95, 1e-9);
  EXPECT_NEAR(s["single"]["at_time"]["l2_6s"].get<double>(), 3.6, 1e-9);
}

// Issue 18.6: a commands shard with no token (or too few) in common with the clips was read as
// "every clip has no command", exit 0.
TEST_F(RobustnessTest, CommandsOfAnotherRunAreRefused) {
  ASSERT_TRUE(WriteCommands(dir_ + "/other.arrow", {{"x", "Keep_Straight"}, {"y", "Slight_Left"}}).ok());
  ASSERT_TRUE(WriteCommands(dir_ + "/few.arrow", {{"a", "Keep_Straight"}, {"x", "Slight_Left"}}).ok());
  ASSERT_TRUE(WriteCommands(dir_ + "/most.arrow", {{"a", "Keep_Straight"}, {"b", "Keep_Straight"},
                                                   {"c", "Slight_Left"}})
                  .ok());
  const std::string run = Base() + " --predictions " + dir_ + "/model.arrow --out " + dir_ + "/r6 --commands ";
  EXPECT_NE(Shell(run + dir_ + "/other.arrow", dir_ + "/err.txt"), 0);
  std::string err = Read(dir_ + "/err.txt");
  EXPECT_NE(err.find("--commands " + dir_ + "/other.arrow"), std::string::npos) << err;
  EXPECT_NE(err.find("0 of the 4 clips"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(dir_ + "/r6"));
  EXPECT_NE(Shell(run + dir_ + "/few.arrow", dir_ + "/err.txt"), 0);  // 1 of 4: under half
  err = Read(dir_ + "/err.txt");
  EXPECT_NE(err.find("1 of the 4 clips"), std::string::npos) << err;
  // 3 of 4 is a partial commands shard, not another run's: scored, the gap said on stderr.
  EXPECT_EQ(Shell(run + dir_ + "/most.arrow", dir_ + "/err.txt"), 0);
  EXPECT_NE(Read(dir_ + "/err.txt").find("1 of the 4 clips have no command"), std::string::npos);
}

// Issue 18.7: two --predictions with one stem gave two identical rows in report.md and one entry
// in metrics.json.
TEST_F(RobustnessTest, TwoShardsOfOneNameAreRefused) {
  fs::create_directories(dir_ + "/one");
  fs::create_directories(dir_ + "/two");
  fs::copy_file(dir_ + "/model.arrow", dir_ + "/one/model.arrow");
  fs::copy_file(dir_ + "/model.arrow", dir_ + "/two/model.arrow");
  const std::string run = Base() + " --out " + dir_ + "/r7 --predictions " + dir_ + "/one/model.arrow --predictions " +
                          dir_ + "/two/model.arrow";
  EXPECT_EQ(Shell(run, dir_ + "/err.txt"), 2);
  const std::string err = Read(dir_ + "/err.txt");
  EXPECT_NE(err.find(dir_ + "/one/model.arrow"), std::string::npos) << err;
  EXPECT_NE(err.find(dir_ + "/two/model.arrow"), std::string::npos) << err;
  EXPECT_NE(err.find("--name"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(dir_ + "/r7"));
  // Named apart they are two entries.
  ASSERT_EQ(Shell(run + " --name first --name second"), 0);
  const json m = json::parse(Read(dir_ + "/r7/metrics.json"));
  EXPECT_TRUE(m.contains("first") && m.contains("second"));
  // A model named like a baseline would replace it in metrics.json.
  EXPECT_EQ(Shell(Base() + " --out " + dir_ + "/r7b --predictions " + dir_ + "/model.arrow --name cv"), 2);
  EXPECT_FALSE(fs::exists(dir_ + "/r7b"));
}

// Issue 18.13: a failed run wrote 5 report files before it exited 2; an earlier report is kept.
TEST_F(RobustnessTest, FailedRunLeavesNothing) {
  const std::string out = dir_ + "/r13";
  const std::string run = Tool("eval-l2") + " -q --clips " + dir_ + "/clips.arrow --bootstrap 20 --predictions " +
                          dir_ + "/model.arrow --out " + out;
  EXPECT_EQ(Shell(run + " --sample-token nope"), 2);
  EXPECT_FALSE(fs::exists(out));
  EXPECT_TRUE(Entries(dir_, ".r13").empty());
  // An earlier report survives a failed run whole.
  ASSERT_EQ(Shell(run), 0);
  const std::string before = Read(out + "/metrics.json");
  ASSERT_FALSE(before.empty());
  EXPECT_EQ(Shell(run + " --sample-token nope"), 2);
  EXPECT_EQ(Read(out + "/metrics.json"), before);
  EXPECT_TRUE(fs::exists(out + "/index.html"));
  EXPECT_TRUE(Entries(dir_, ".r13").empty());
}

// A new report replaces an earlier one whole: no figure of the earlier run is left beside it.
TEST_F(RobustnessTest, ReportReplacesTheEarlierOneWhole) {
  const std::string out = dir_ + "/r13";
  const std::string run = Tool("eval-l2") + " -q --clips " + dir_ + "/clips.arrow --bootstrap 20 --predictions " +
                          dir_ + "/model.arrow --out " + out;
  ASSERT_EQ(Shell(run), 0);
  ASSERT_FALSE(Entries(out, "bev_").empty());
  ASSERT_EQ(Shell(run + " --no-figures"), 0);
  EXPECT_TRUE(Entries(out, "bev_").empty());
  EXPECT_FALSE(fs::exists(out + "/l2_vs_horizon.png"));
  EXPECT_TRUE(fs::exists(out + "/metrics.json"));
  // A directory eval-l2 did not write is not replaced.
  fs::create_directories(dir_ + "/mine");
  ASSERT_TRUE(WriteFileAtomic(dir_ + "/mine/notes.txt", "keep me\n").ok());
  EXPECT_EQ(Shell(Base() + " --predictions " + dir_ + "/model.arrow --out " + dir_ + "/mine", dir_ + "/err.txt"), 2);
  EXPECT_NE(Read(dir_ + "/err.txt").find("notes.txt"), std::string::npos);
  EXPECT_EQ(Read(dir_ + "/mine/notes.txt"), "keep me\n");
  EXPECT_FALSE(fs::exists(dir_ + "/mine/metrics.json"));
}

// Every file a report needs: the fixed ones and whatever index.html shows or links.
::testing::AssertionResult ReportComplete(const std::string& out) {
  for (const char* f : {"metrics.json", "report.json", "report.md", "per_clip.arrow", "index.html"}) {
    if (!fs::exists(out + "/" + f)) return ::testing::AssertionFailure() << out << " lacks " << f;
  }
  const std::string html = Read(out + "/index.html");
  if (html.find("</html>") == std::string::npos) return ::testing::AssertionFailure() << "index.html is cut short";
  const std::regex ref("(src|href)=\"([^\"]+)\"");
  int figures = 0;
  for (auto it = std::sregex_iterator(html.begin(), html.end(), ref); it != std::sregex_iterator(); ++it) {
    const std::string file = (*it)[2];
    if (!fs::exists(out + "/" + file)) return ::testing::AssertionFailure() << out << " lacks " << file;
    figures += file.size() > 4 && file.substr(file.size() - 4) == ".png";
  }
  if (figures == 0) return ::testing::AssertionFailure() << "index.html shows no figure";
  return ::testing::AssertionSuccess();
}

// Issue 18.13: killed at 0.15-0.7 s, eval-l2 left its report under the final name without
// index.html or some figures. Killed at 0.1 ... 1.0 s, with and without an earlier report there,
// the report directory is absent or whole; the temps of the killed runs go with the next run.
TEST_F(RobustnessTest, KilledRunLeavesNoPartialReport) {
  std::vector<TestClip> clips;
  std::vector<TestPrediction> rows;
  for (int i = 0; i < 3000; ++i) {
    TestClip c;
    c.token = "k" + std::to_string(i);
    c.scene = "scene-" + std::to_string(i % 20);
    c.gt = Straight(2.0 + 0.001 * i);
    c.speed = 2.0;
    c.agents = {{2, 4.0, 3.0}, {6, 9.0, -3.0}};
    clips.push_back(c);
    rows.push_back({c.token, {Ramp(0.01 * (i % 7)), Ramp(0.02), Ramp(0.03)}});
  }
  ASSERT_TRUE(testing::WriteTestClips(dir_ + "/many.arrow", clips).ok());
  ASSERT_TRUE(testing::WriteTestPredictions(dir_ + "/many_pred.arrow", rows).ok());
  const std::string out = dir_ + "/killed";
  const std::string command = "exec " + Tool("eval-l2") + " -q --clips " + dir_ + "/many.arrow --predictions " + dir_ +
                              "/many_pred.arrow --bootstrap 200 --out " + out + " 2>/dev/null";
  auto run_for = [&](double seconds) {
    pid_t pid = 0;
    const char* argv[] = {"/bin/sh", "-c", command.c_str(), nullptr};
    EXPECT_EQ(posix_spawn(&pid, "/bin/sh", nullptr, nullptr, const_cast<char**>(argv), environ), 0);
    if (seconds > 0) {
      std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
      ::kill(pid, SIGKILL);
    }
    int status = 0;
    ::waitpid(pid, &status, 0);
    return status;
  };
  // Kill offsets are fractions of a whole run on this machine, so that they fall inside the run
  // however fast the machine is: of the fastest of three (one run alone can be slowed by the rest
  // of a parallel ctest, and kills timed by it then land after the later, faster runs ended).
  double run_s = 1e30;
  for (int i = 0; i < 3; ++i) {
    const auto start = std::chrono::steady_clock::now();
    ASSERT_EQ(run_for(0), 0);
    run_s = std::min(run_s, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    fs::remove_all(out);
  }
  int killed_mid_run = 0;
  for (int with_earlier = 0; with_earlier < 2; ++with_earlier) {
    if (with_earlier) {
      ASSERT_EQ(run_for(0), 0);
      ASSERT_TRUE(ReportComplete(out));
    }
    for (int tenth = 1; tenth <= 9; ++tenth) {
      const double t = run_s * tenth * 0.09;  // 9 % .. 81 % of the fastest run
      const int status = run_for(t);
      killed_mid_run += WIFSIGNALED(status);
      if (with_earlier || fs::exists(out)) {
        EXPECT_TRUE(ReportComplete(out)) << "killed at " << t << " s";
      }
    }
  }
  EXPECT_GT(killed_mid_run, 10) << "the runs ended before the kills: make them longer";
  ASSERT_EQ(run_for(0), 0);
  EXPECT_TRUE(ReportComplete(out));
  EXPECT_TRUE(Entries(dir_, ".killed").empty()) << "temps of killed runs are left";
}

}  // namespace
}  // namespace navidrive::eval
