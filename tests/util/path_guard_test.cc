// SameFile / CheckOutputsDistinct (an output must never be an input under another spelling) and
// RemoveStaleTemps (the temps of killed writers are removed, live writers' are kept).
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "util/file.h"

namespace navidrive {
namespace {

namespace fs = std::filesystem;

class PathGuard : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (fs::temp_directory_path() / ("navidrive_path_guard_" + std::to_string(::getpid()) + "_" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name()))
               .string();
    fs::remove_all(dir_);
    fs::create_directories(dir_ + "/sub");
    std::ofstream(dir_ + "/c.arrow") << "clips";
    std::ofstream(dir_ + "/d.arrow") << "other";
    fs::create_symlink("c.arrow", dir_ + "/link.arrow");
    fs::create_hard_link(dir_ + "/c.arrow", dir_ + "/hard.arrow");
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string P(const std::string& name) const { return dir_ + "/" + name; }
  std::string dir_;
};

TEST_F(PathGuard, EveryAliasOfAnExistingFileIsTheSameFile) {
  for (const char* alias : {"c.arrow", "./c.arrow", "sub/../c.arrow", "sub/./../c.arrow", "link.arrow",
                                  "hard.arrow"}) {
    EXPECT_TRUE(SameFile(P("c.arrow"), P(alias))) << alias;
  }
  EXPECT_FALSE(SameFile(P("c.arrow"), P("d.arrow")));
  EXPECT_FALSE(SameFile(P("c.arrow"), P("new.arrow")));
}

TEST_F(PathGuard, PathsThatDoNotExistYetCompareByTheirResolvedName) {
  EXPECT_TRUE(SameFile(P("x.arrow"), P("./x.arrow")));
  EXPECT_TRUE(SameFile(P("x.arrow"), P("sub/../x.arrow")));
  EXPECT_FALSE(SameFile(P("x.arrow"), P("y.arrow")));
}

TEST_F(PathGuard, RefusalNamesBothPathsAndBothFlags) {
  const Status st = CheckOutputsDistinct({{"--out", P("./c.arrow")}}, {{"--clips", P("c.arrow")}});
  ASSERT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("--out " + P("./c.arrow") + " is the same file as --clips " + P("c.arrow")),
            std::string::npos)
      << st.message();
  EXPECT_TRUE(CheckOutputsDistinct({{"--out", P("n.arrow")}}, {{"--clips", P("c.arrow")}, {"--reasons", ""}}).ok());
}

TEST_F(PathGuard, OutputsMustDifferFromEachOther) {
  const Status st = CheckOutputsDistinct({{"--out", P("x.arrow")}, {"--navidrive-jsonl", P("./x.arrow")}}, {});
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("one output would replace the other"), std::string::npos) << st.message();
}

TEST_F(PathGuard, AnOutputDirectoryMustNotHoldAnInput) {
  const Status st = CheckOutputsDistinct({{"--out", dir_, true}}, {{"--clips", P("sub/../c.arrow")}});
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("contains --clips"), std::string::npos) << st.message();
  // A sibling whose name starts with the directory's is not inside it.
  fs::create_directories(dir_ + "/rep");
  std::ofstream(dir_ + "/report.arrow") << "x";
  EXPECT_TRUE(CheckOutputsDistinct({{"--out", P("rep"), true}}, {{"--clips", P("report.arrow")}}).ok());
  // A file output is not a directory: nothing is "inside" it.
  EXPECT_TRUE(CheckOutputsDistinct({{"--out", dir_}}, {{"--clips", P("c.arrow")}}).ok());
}

// A pid that no process has: a child that has exited and been reaped.
pid_t DeadPid() {
  const pid_t pid = ::fork();
  if (pid == 0) ::_exit(0);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return pid;
}

TEST_F(PathGuard, StaleTempsOfDeadWritersAreRemovedLiveOnesKept) {
  const std::string dead = std::to_string(DeadPid());
  const std::string mine = std::to_string(::getpid());
  fs::create_directories(P(".root.tmp-" + dead + "/v1.0-mini"));
  std::ofstream(P(".root.tmp-" + dead + "-3")) << "partial";
  fs::create_directories(P(".root.tmp-" + mine));  // this process: in progress
  fs::create_directories(P(".root.tmp-1"));        // init is alive
  fs::create_directories(P(".root.tmp-junk"));     // not our pattern
  fs::create_directories(P(".other.tmp-" + dead));  // another output's temp
  EXPECT_EQ(RemoveStaleTemps(P("root")), 2);
  EXPECT_FALSE(fs::exists(P(".root.tmp-" + dead)));
  EXPECT_FALSE(fs::exists(P(".root.tmp-" + dead + "-3")));
  for (const std::string& kept : {".root.tmp-" + mine, std::string(".root.tmp-1"), std::string(".root.tmp-junk"),
                                 ".other.tmp-" + dead}) {
    EXPECT_TRUE(fs::exists(P(kept))) << kept;
  }
}

TEST_F(PathGuard, AnOutputUnderAFileSaysItIsNotADirectory) {
  const Status st = WriteFileAtomic(P("c.arrow/x.arrow"), "x");
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("is not a directory"), std::string::npos) << st.message();
  EXPECT_NE(WriteFileAtomic(P("nodir/x.arrow"), "x").message().find("does not exist"), std::string::npos);
}

}  // namespace
}  // namespace navidrive
