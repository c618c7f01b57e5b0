// util AtomicFileSet, the commit of several files into one directory that driver-sft split and
// nusc-slice import-navidrive use: nothing under the final names before Commit(), nothing after a
// set that is dropped, files of the directory's own kept, temps of killed runs removed.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <set>

#include "util/file.h"

namespace navidrive {
namespace {

namespace fs = std::filesystem;

std::string Scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("navidrive_file_set_" + std::to_string(::getpid())) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

std::set<std::string> Names(const std::string& dir) {
  std::set<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.insert(e.path().filename().string());
  return out;
}

std::string Read(const std::string& path) {
  auto s = ReadFileToString(path);
  return s.ok() ? *s : "<missing>";
}

TEST(AtomicFileSet, NewDirectoryAppearsWholeAtCommit) {
  const std::string base = Scratch("new");
  auto set = AtomicFileSet::Create(base + "/a/b/out");  // parents are made
  ASSERT_TRUE(set.ok()) << set.status().ToString();
  ASSERT_TRUE(WriteFileAtomic((*set)->TempPath("x.arrow"), "x").ok());
  ASSERT_TRUE(WriteFileAtomic((*set)->TempPath("y.arrow"), "y").ok());
  EXPECT_FALSE(fs::exists(base + "/a/b/out"));
  ASSERT_TRUE((*set)->Commit().ok());
  EXPECT_EQ(Names(base + "/a/b/out"), (std::set<std::string>{"x.arrow", "y.arrow"}));
  EXPECT_EQ(Names(base + "/a/b"), std::set<std::string>{"out"});  // no temp beside it
}

TEST(AtomicFileSet, ExistingDirectoryKeepsItsOwnFiles) {
  const std::string dir = Scratch("existing");
  ASSERT_TRUE(WriteFileAtomic(dir + "/mine.txt", "mine").ok());
  ASSERT_TRUE(WriteFileAtomic(dir + "/x.arrow", "old").ok());
  auto set = AtomicFileSet::Create(dir + "/.");  // "." names the directory itself
  ASSERT_TRUE(set.ok()) << set.status().ToString();
  ASSERT_TRUE(WriteFileAtomic((*set)->TempPath("x.arrow"), "new").ok());
  ASSERT_TRUE(WriteFileAtomic((*set)->TempPath("y.arrow"), "y").ok());
  EXPECT_EQ(Read(dir + "/x.arrow"), "old");  // nothing moves before Commit
  EXPECT_FALSE(fs::exists(dir + "/y.arrow"));
  ASSERT_TRUE((*set)->Commit().ok());
  EXPECT_EQ(Names(dir), (std::set<std::string>{"mine.txt", "x.arrow", "y.arrow"}));
  EXPECT_EQ(Read(dir + "/x.arrow"), "new");
  EXPECT_EQ(Read(dir + "/mine.txt"), "mine");
  for (const std::string& name : Names(fs::path(dir).parent_path().string())) {
    EXPECT_EQ(name.find(".existing.tmp-"), std::string::npos) << "temp left: " << name;
  }
}

TEST(AtomicFileSet, DroppedSetLeavesNothing) {
  const std::string base = Scratch("dropped");
  fs::create_directories(base + "/kept");
  ASSERT_TRUE(WriteFileAtomic(base + "/kept/x.arrow", "old").ok());
  for (const std::string name : {"fresh", "kept"}) {
    auto set = AtomicFileSet::Create(base + "/" + name);
    ASSERT_TRUE(set.ok());
    ASSERT_TRUE(WriteFileAtomic((*set)->TempPath("x.arrow"), "new").ok());
  }  // a failed run: the sets are destroyed uncommitted
  EXPECT_EQ(Names(base), std::set<std::string>{"kept"});
  EXPECT_EQ(Names(base + "/kept"), std::set<std::string>{"x.arrow"});
  EXPECT_EQ(Read(base + "/kept/x.arrow"), "old");
}

TEST(AtomicFileSet, TempOfAKilledRunIsRemoved) {
  const std::string base = Scratch("stale");
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ::waitpid(child, nullptr, 0);  // a pid that is gone, as a killed run's
  const std::string stale = base + "/.out.tmp-" + std::to_string(child);
  fs::create_directories(stale);
  ASSERT_TRUE(WriteFileAtomic(stale + "/x.arrow", "half").ok());
  auto set = AtomicFileSet::Create(base + "/out");
  ASSERT_TRUE(set.ok());
  EXPECT_FALSE(fs::exists(stale));
  ASSERT_TRUE((*set)->Commit().ok());
  EXPECT_EQ(Names(base), std::set<std::string>{"out"});
  EXPECT_TRUE(Names(base + "/out").empty());
}

// Into an existing directory the set is put in place in one step: the new directory, holding the
// set and hard links to the old one's own entries (files, subdirectories, symlinks), is exchanged
// with it. A kill can leave the old set or the new one, never a mix of the two.
TEST(AtomicFileSet, ExistingDirectoryIsReplacedInOneStepWithItsOwnEntries) {
  const std::string dir = Scratch("whole");
  ASSERT_TRUE(WriteFileAtomic(dir + "/mine.txt", "mine").ok());
  ASSERT_TRUE(WriteFileAtomic(dir + "/x.arrow", "old x").ok());
  ASSERT_TRUE(WriteFileAtomic(dir + "/y.arrow", "old y").ok());
  fs::create_directories(dir + "/variant/model");
  ASSERT_TRUE(WriteFileAtomic(dir + "/variant/model/model.pt", "weights").ok());
  fs::create_symlink("mine.txt", dir + "/link.txt");
  struct stat before {}, mine_before {};
  ASSERT_EQ(::stat(dir.c_str(), &before), 0);
  ASSERT_EQ(::stat((dir + "/mine.txt").c_str(), &mine_before), 0);

  auto set = AtomicFileSet::Create(dir);
  ASSERT_TRUE(set.ok()) << set.status().ToString();
  ASSERT_TRUE(WriteFileAtomic((*set)->TempPath("x.arrow"), "new x").ok());
  ASSERT_TRUE(WriteFileAtomic((*set)->TempPath("y.arrow"), "new y").ok());
  ASSERT_TRUE((*set)->Commit().ok());

  struct stat after {}, mine_after {};
  ASSERT_EQ(::stat(dir.c_str(), &after), 0);
  EXPECT_NE(after.st_ino, before.st_ino) << "the files were renamed in one by one, not the directory in whole";
  EXPECT_EQ(Names(dir), (std::set<std::string>{"link.txt", "mine.txt", "variant", "x.arrow", "y.arrow"}));
  EXPECT_EQ(Read(dir + "/x.arrow"), "new x");
  EXPECT_EQ(Read(dir + "/y.arrow"), "new y");
  EXPECT_EQ(Read(dir + "/variant/model/model.pt"), "weights");
  EXPECT_TRUE(fs::is_symlink(dir + "/link.txt"));
  EXPECT_EQ(Read(dir + "/link.txt"), "mine");
  ASSERT_EQ(::stat((dir + "/mine.txt").c_str(), &mine_after), 0);
  EXPECT_EQ(mine_after.st_ino, mine_before.st_ino) << "the directory's own file was copied, not linked";
  EXPECT_EQ(Names(fs::path(dir).parent_path().string()), std::set<std::string>{"whole"}) << "a temp was left";
}

}  // namespace
}  // namespace navidrive
