// navi-stage's rule: rerun exactly when the command, the tool or an input's content changed, or an
// output is missing or modified; never because of timestamps alone; failures leave no manifest.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <sys/wait.h>
#include <unistd.h>

#include "pipeline/stage.h"
#include "pipeline/stage_lock.h"
#include "util/file.h"

namespace navidrive::pipeline {
namespace {

namespace fs = std::filesystem;

struct Sandbox {
  std::string dir;
  Sandbox() {
    dir = (fs::temp_directory_path() / ("navidrive_stage_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name()))
              .string();
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  std::string operator()(const std::string& name) const { return dir + "/" + name; }
};

void Write(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

// A stage that appends a line to a counter file each time its command really runs.
StageSpec CopyStage(const Sandbox& s, const std::string& extra_arg = "") {
  StageSpec spec;
  spec.name = "copy";
  spec.manifest_path = s("out.manifest.json");
  spec.inputs = {s("in.txt")};
  spec.outputs = {s("out.txt")};
  spec.command = {"/bin/sh", "-c", "cat \"$0\" > \"$1\"; echo run >> \"$2\"" + extra_arg, s("in.txt"), s("out.txt"),
                  s("runs.log")};
  return spec;
}

int Runs(const Sandbox& s) {
  std::ifstream in(s("runs.log"));
  int n = 0;
  for (std::string line; std::getline(in, line);) ++n;
  return n;
}

TEST(Stage, RunsOnceThenOnlyWhenContentOrCommandChanges) {
  Sandbox s;
  Write(s("in.txt"), "hello\n");
  StageResult r;
  ASSERT_TRUE(RunStage(CopyStage(s), &r).ok());
  EXPECT_TRUE(r.ran);
  EXPECT_EQ(r.reason, "no manifest");
  ASSERT_TRUE(RunStage(CopyStage(s), &r).ok());
  EXPECT_FALSE(r.ran);
  EXPECT_EQ(Runs(s), 1);

  // Touching the input (same bytes, new mtime) reruns nothing.
  fs::last_write_time(s("in.txt"), fs::file_time_type::clock::now() + std::chrono::seconds(5));
  ASSERT_TRUE(RunStage(CopyStage(s), &r).ok());
  EXPECT_FALSE(r.ran);

  Write(s("in.txt"), "hello again\n");
  ASSERT_TRUE(RunStage(CopyStage(s), &r).ok());
  EXPECT_TRUE(r.ran);
  EXPECT_EQ(r.reason, "input " + s("in.txt") + " changed");

  ASSERT_TRUE(RunStage(CopyStage(s, " # another parameter"), &r).ok());
  EXPECT_TRUE(r.ran);
  EXPECT_EQ(r.reason, "command changed");
  EXPECT_EQ(Runs(s), 3);
  EXPECT_EQ(ReadFileToString(s("out.txt")).value(), "hello again\n");
}

TEST(Stage, MissingOrEditedOutputReruns) {
  Sandbox s;
  Write(s("in.txt"), "x\n");
  StageResult r;
  ASSERT_TRUE(RunStage(CopyStage(s), &r).ok());
  Write(s("out.txt"), "hand edit\n");
  ASSERT_TRUE(RunStage(CopyStage(s), &r).ok());
  EXPECT_EQ(r.reason, "output " + s("out.txt") + " modified since the last run");
  fs::remove(s("out.txt"));
  ASSERT_TRUE(RunStage(CopyStage(s), &r).ok());
  EXPECT_EQ(r.reason, "output " + s("out.txt") + " missing");
  EXPECT_EQ(Runs(s), 3);
}

TEST(Stage, FailureReportsTheExitCodeAndLeavesNoManifest) {
  Sandbox s;
  Write(s("in.txt"), "x\n");
  StageResult r;
  ASSERT_TRUE(RunStage(CopyStage(s), &r).ok());
  StageSpec failing = CopyStage(s);
  failing.command = {"/bin/sh", "-c", "exit 7"};
  const Status st = RunStage(failing, &r);
  EXPECT_FALSE(st.ok());
  EXPECT_EQ(r.exit_code, 7);
  EXPECT_NE(st.message().find("exited with code 7"), std::string::npos) << st.message();
  EXPECT_FALSE(fs::exists(s("out.manifest.json")));
  // The next run of the good command runs again instead of trusting old outputs.
  ASSERT_TRUE(RunStage(CopyStage(s), &r).ok());
  EXPECT_TRUE(r.ran);
}

TEST(Stage, DirectoryHashesFollowContentNotTimes) {
  Sandbox s;
  fs::create_directories(s("d/sub"));
  Write(s("d/a.txt"), "a");
  Write(s("d/sub/b.txt"), "b");
  const std::string h1 = HashPath(s("d")).value();
  fs::last_write_time(s("d/a.txt"), fs::file_time_type::clock::now() + std::chrono::seconds(9));
  EXPECT_EQ(HashPath(s("d")).value(), h1);
  Write(s("d/sub/b.txt"), "B");
  EXPECT_NE(HashPath(s("d")).value(), h1);
  fs::rename(s("d/sub/b.txt"), s("d/sub/c.txt"));
  EXPECT_NE(HashPath(s("d")).value(), h1);
  EXPECT_EQ(HashPath(s("nothing-here")).status().code(), StatusCode::kNotFound);
}

// The manifest is removed before the command runs and written after it: as an input it would be
// deleted, as an output overwritten with JSON. Both are refused before anything runs.
TEST(Stage, ManifestThatIsAnInputOrAnOutputIsRefused) {
  Sandbox s;
  Write(s("in.txt"), "x\n");
  StageResult r;
  StageSpec as_input = CopyStage(s);
  as_input.manifest_path = s("sub/../in.txt");
  fs::create_directories(s("sub"));
  Status st = RunStage(as_input, &r);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("is the same file as --in " + s("in.txt")), std::string::npos) << st.message();
  EXPECT_EQ(ReadFileToString(s("in.txt")).value(), "x\n");
  StageSpec as_output = CopyStage(s);
  as_output.manifest_path = s("./out.txt");
  st = RunStage(as_output, &r);
  EXPECT_NE(st.message().find("is the same file as --out " + s("out.txt")), std::string::npos) << st.message();
  EXPECT_EQ(Runs(s), 0);
}

TEST(Stage, MissingManifestDirectoryIsRefusedBeforeTheCommandRuns) {
  Sandbox s;
  Write(s("in.txt"), "x\n");
  StageSpec spec = CopyStage(s);
  spec.manifest_path = s("nodir/out.manifest.json");
  StageResult r;
  const Status st = RunStage(spec, &r);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find(s("nodir") + " does not exist"), std::string::npos) << st.message();
  EXPECT_FALSE(r.ran);
  EXPECT_EQ(Runs(s), 0);
}

// make shows only a number: the stage's error spells out a signal and the shell's 127 / 128 + N.
TEST(Stage, FailedCommandIsDescribed) {
  Sandbox s;
  Write(s("in.txt"), "x\n");
  StageResult r;
  StageSpec spec = CopyStage(s);
  spec.command = {"/bin/sh", "-c", "kill -SEGV $$"};
  Status st = RunStage(spec, &r);
  EXPECT_EQ(st.code(), StatusCode::kAborted);
  EXPECT_NE(st.message().find("was killed by signal 11 (Segmentation fault)"), std::string::npos) << st.message();
  EXPECT_EQ(r.exit_code, 139);
  spec.command = {s("no-such-tool")};
  st = RunStage(spec, &r);
  EXPECT_NE(st.message().find("exited with code 127: the command was not found"), std::string::npos) << st.message();
  spec.command = {"/bin/sh", "-c", "exit 3"};
  st = RunStage(spec, &r);
  EXPECT_NE(st.message().find("`/bin/sh` exited with code 3"), std::string::npos) << st.message();
}

// A directory output of the stage's previous run (driver-sft train's model) is removed before the
// stage runs again, so the tool never finds the old run's files in it; one edited since is kept.
TEST(Stage, RerunStartsFromNoneOfThePreviousRunsDirectory) {
  Sandbox s;
  Write(s("in.txt"), "x\n");
  StageSpec spec;
  spec.name = "train";
  spec.manifest_path = s("model.manifest.json");
  spec.inputs = {s("in.txt")};
  spec.outputs = {s("model")};
  // Like train without --overwrite: refuses a directory that holds a run's file.
  const std::string body = "test ! -e \"$0/config.json\" || exit 2; mkdir -p \"$0\" && cp \"$1\" \"$0/config.json\"";
  spec.command = {"/bin/sh", "-c", body, s("model"), s("in.txt")};
  StageResult r;
  ASSERT_TRUE(RunStage(spec, &r).ok());
  Write(s("in.txt"), "y\n");
  const Status rerun = RunStage(spec, &r);
  ASSERT_TRUE(rerun.ok()) << rerun.ToString();
  EXPECT_TRUE(r.ran);
  EXPECT_EQ(ReadFileToString(s("model/config.json")).value(), "y\n");
  // Edited by hand since the last run: the stage reruns, and the directory is not removed under it.
  Write(s("model/notes.txt"), "mine");
  Write(s("in.txt"), "z\n");
  EXPECT_FALSE(RunStage(spec, &r).ok());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(ReadFileToString(s("model/notes.txt")).value(), "mine");
}

// Two runs on one manifest: the second waits for the first (it says so, naming the holder's pid)
// and runs after it, or with --no-wait fails at once naming it; the lock file goes with the lock.
TEST(Stage, ASecondRunOnOneManifestWaitsOrFailsNamingTheHolder) {
  Sandbox s;
  Write(s("in.txt"), "x\n");
  // The waiting run, in a child forked before the lock is taken (so it holds no copy of it), its
  // log on a pipe; it starts when told through `go`.
  int log_pipe[2], go[2];
  ASSERT_EQ(::pipe(log_pipe), 0);
  ASSERT_EQ(::pipe(go), 0);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(log_pipe[1], 2);
    char start;
    if (::read(go[0], &start, 1) != 1) ::_exit(2);
    StageResult wr;
    ::_exit(RunStage(CopyStage(s), &wr).ok() && wr.ran ? 0 : 1);
  }
  ::close(log_pipe[1]);
  auto held = StageLock::Acquire(s("out.manifest.json"), "holder", true);
  ASSERT_TRUE(held.ok()) << held.status().ToString();
  StageSpec spec = CopyStage(s);
  spec.wait = false;
  StageResult r;
  const Status refused = RunStage(spec, &r);
  EXPECT_EQ(refused.code(), StatusCode::kAborted) << refused.ToString();
  EXPECT_NE(refused.message().find("another navi-stage (pid " + std::to_string(::getpid()) + ") is running it"),
            std::string::npos)
      << refused.message();
  EXPECT_EQ(Runs(s), 0);

  ASSERT_EQ(::write(go[1], "g", 1), 1);
  std::string log_text;
  char c;
  // Its log up to the end of the line that says it waits.
  while (!(log_text.find("waiting for") != std::string::npos && log_text.back() == '\n') &&
         ::read(log_pipe[0], &c, 1) == 1) {
    log_text += c;
  }
  EXPECT_NE(log_text.find("waiting for navi-stage pid " + std::to_string(::getpid())), std::string::npos) << log_text;
  EXPECT_EQ(Runs(s), 0) << "the waiting run ran its command under another's lock";
  held->reset();  // released: the waiter goes on
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  for (int fd : {log_pipe[0], go[0], go[1]}) ::close(fd);
  EXPECT_EQ(Runs(s), 1);
  EXPECT_FALSE(fs::exists(StageLock::LockPath(s("out.manifest.json"))));
  ASSERT_TRUE(RunStage(spec, &r).ok());  // free again: --no-wait runs (up to date)
  EXPECT_FALSE(r.ran);
}

TEST(Stage, AnInputThatIsAnOutputIsRefused) {
  Sandbox s;
  Write(s("in.txt"), "x\n");
  StageSpec spec = CopyStage(s);
  spec.outputs = {s("./in.txt")};
  const Status st = spec.Check();
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("is the same file as --in"), std::string::npos) << st.message();
}

}  // namespace
}  // namespace navidrive::pipeline
