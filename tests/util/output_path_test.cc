// Where an output is written: a device, a FIFO or /dev/fd/N is written as it is (never replaced
// by a regular file), a symlink's target is replaced (the link stays), long names get temps that
// fit in NAME_MAX, and paths past the system's limits are refused saying so. A FIFO as an input is
// refused instead of blocking.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <limits.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "util/file.h"
#include "util/output_path.h"

namespace navidrive {
namespace {

namespace fs = std::filesystem;

class OutputPathTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (fs::temp_directory_path() / ("navidrive_output_path_" + std::to_string(::getpid()) + "_" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name()))
               .string();
    fs::remove_all(dir_);
    fs::create_directories(dir_ + "/real");
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string P(const std::string& name) const { return dir_ + "/" + name; }
  static std::string Slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  }
  static std::string ReadAvailable(int fd) {
    std::string got;
    char buf[256];
    for (ssize_t n; (n = ::read(fd, buf, sizeof(buf))) > 0;) got.append(buf, static_cast<size_t>(n));
    return got;
  }
  std::string dir_;
};

TEST_F(OutputPathTest, ACharacterDeviceIsWrittenToNotReplaced) {
  // A twin of /dev/null (1, 3) inside the test directory, so a writer that replaces it harms nothing.
  const std::string dev = P("null");
  if (::mknod(dev.c_str(), S_IFCHR | 0666, ::makedev(1, 3)) != 0) {
    GTEST_SKIP() << "mknod needs CAP_MKNOD (run as root): " << std::strerror(errno);
  }
  ASSERT_TRUE(WriteFileAtomic(dev, "6778 bytes of commands").ok());
  struct stat st {};
  ASSERT_EQ(::lstat(dev.c_str(), &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode)) << "the device was replaced by a file";
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 2) << "a temp was left";
}

TEST_F(OutputPathTest, AFifoIsWrittenToNotReplaced) {
  const std::string fifo = P("pipe");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // A reader already open (non-blocking), so the writer's open does not wait for one.
  const int reader = ::open(fifo.c_str(), O_RDONLY | O_NONBLOCK);
  ASSERT_GE(reader, 0);
  ASSERT_TRUE(WriteFileAtomic(fifo, "through the pipe").ok());
  EXPECT_EQ(ReadAvailable(reader), "through the pipe");
  ::close(reader);
  struct stat st {};
  ASSERT_EQ(::lstat(fifo.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode));
}

TEST_F(OutputPathTest, DevFdNamesAnOpenDescriptor) {
  for (const std::string prefix : {"/dev/fd/", "/proc/self/fd/"}) {
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    const Status st = WriteFileAtomic(prefix + std::to_string(fds[1]), "to stdout");
    ::close(fds[1]);
    EXPECT_TRUE(st.ok()) << prefix << ": " << st.ToString();
    EXPECT_EQ(ReadAvailable(fds[0]), st.ok() ? "to stdout" : "") << prefix;
    ::close(fds[0]);
  }
  const Status closed = WriteFileAtomic("/dev/fd/1000", "x");
  EXPECT_NE(closed.message().find("descriptor 1000 is not open"), std::string::npos) << closed.ToString();
}

TEST_F(OutputPathTest, ASymlinkKeepsItsPlaceAndItsTargetGetsTheBytes) {
  std::ofstream(P("real/target.arrow")) << "stale";
  fs::create_symlink("real/target.arrow", P("link.arrow"));
  fs::create_symlink("link.arrow", P("link2.arrow"));  // a chain of two
  ASSERT_TRUE(WriteFileAtomic(P("link2.arrow"), "fresh").ok());
  EXPECT_TRUE(fs::is_symlink(P("link.arrow")));
  EXPECT_TRUE(fs::is_symlink(P("link2.arrow")));
  EXPECT_EQ(Slurp(P("real/target.arrow")), "fresh");
  // A dangling link: its target is created, as a shell's `>` does.
  fs::create_symlink("real/new.arrow", P("dangling.arrow"));
  ASSERT_TRUE(WriteFileAtomic(P("dangling.arrow"), "made").ok());
  EXPECT_TRUE(fs::is_symlink(P("dangling.arrow")));
  EXPECT_EQ(Slurp(P("real/new.arrow")), "made");
}

TEST_F(OutputPathTest, ASymlinkToADirectoryOutputKeepsItsPlace) {
  fs::create_directories(P("real/model"));
  std::ofstream(P("real/model/old.txt")) << "old";
  fs::create_symlink("real/model", P("model"));
  auto dir = AtomicDirectory::Create(P("model"));
  ASSERT_TRUE(dir.ok()) << dir.status().ToString();
  std::ofstream((*dir)->path() + "/new.txt") << "new";
  ASSERT_TRUE((*dir)->Commit().ok());
  EXPECT_TRUE(fs::is_symlink(P("model")));
  EXPECT_TRUE(fs::exists(P("real/model/new.txt")));
  EXPECT_FALSE(fs::exists(P("real/model/old.txt")));
}

TEST_F(OutputPathTest, ANameOf254CharactersCanBeWrittenAndItsStaleTempsRemoved) {
  const std::string name(254, 'n');
  ASSERT_TRUE(WriteFileAtomic(P(name), "long").ok());
  EXPECT_EQ(Slurp(P(name)), "long");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 2) << "a temp was left";
  // A killed writer's temp of that name (pid 2^22 + 1 is above Linux's pid_max default).
  const std::string stale = P(TempPrefix(name) + "4194305-0");
  ASSERT_LE(fs::path(stale).filename().string().size(), static_cast<size_t>(NAME_MAX));
  std::ofstream(stale) << "partial";
  ASSERT_TRUE(fs::exists(stale));
  EXPECT_EQ(RemoveStaleTemps(P(name)), 1);
  EXPECT_FALSE(fs::exists(stale));
}

TEST_F(OutputPathTest, PathsPastTheSystemsLimitsAreRefusedSayingSo) {
  const Status name = WriteFileAtomic(P(std::string(256, 'n')), "x");
  EXPECT_EQ(name.code(), StatusCode::kInvalidArgument) << name.ToString();
  EXPECT_NE(name.message().find("256 characters long; the system's limit for one name is 255 (NAME_MAX)"),
            std::string::npos)
      << name.message();
  std::string deep = dir_;
  while (deep.size() <= PATH_MAX) deep += "/" + std::string(200, 'd');
  const Status path = WriteFileAtomic(deep + "/x.arrow", "x");
  EXPECT_EQ(path.code(), StatusCode::kInvalidArgument) << path.ToString();
  EXPECT_NE(path.message().find("(PATH_MAX)"), std::string::npos) << path.message();
  EXPECT_EQ(path.message().find("does not exist"), std::string::npos) << path.message();
}

TEST_F(OutputPathTest, ADirectoryIsNotAFileOutput) {
  const Status st = WriteFileAtomic(P("real"), "x");
  EXPECT_NE(st.message().find("is a directory"), std::string::npos) << st.ToString();
  EXPECT_TRUE(fs::is_directory(P("real")));
}

TEST_F(OutputPathTest, AFifoAsAnInputIsRefusedNotWaitedOn) {
  const std::string fifo = P("in.jsonl");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // In a child with an alarm: a reader that blocks on the writer-less FIFO dies by SIGALRM.
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::alarm(10);
    const auto file = MappedFile::Open(fifo);
    const bool refused = !file.ok() && file.status().message().find("is a FIFO") != std::string::npos;
    ::_exit(refused ? 0 : 1);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(WIFEXITED(status)) << "blocked on the FIFO until killed by signal " << WTERMSIG(status);
  EXPECT_EQ(WIFEXITED(status) ? WEXITSTATUS(status) : -1, 0) << "not refused with a message naming the FIFO";
}

}  // namespace
}  // namespace navidrive
