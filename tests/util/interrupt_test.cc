// SIGINT / SIGTERM during a write: the process's temps (an AtomicFile's, an AtomicDirectory's) are
// removed before it ends, and it still ends by that signal. The child says through a pipe when its
// temps exist; the parent signals it then (no sleeps).
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>

#include "util/file.h"
#include "util/interrupt.h"

namespace navidrive {
namespace {

namespace fs = std::filesystem;

// Entries of `dir` whose name holds ".tmp-".
int Temps(const fs::path& dir) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.path().filename().string().find(".tmp-") != std::string::npos;
  return n;
}

TEST(Interrupt, SignalRemovesTheTempsAndEndsTheProcessByIt) {
  for (const int sig : {SIGINT, SIGTERM}) {
    const fs::path dir = fs::temp_directory_path() / ("navidrive_interrupt_" + std::to_string(::getpid()) + "_" +
                                                      std::to_string(sig));
    fs::remove_all(dir);
    fs::create_directories(dir);
    int ready[2], hold[2];
    ASSERT_EQ(::pipe(ready), 0);
    ASSERT_EQ(::pipe(hold), 0);
    const pid_t pid = ::fork();
    if (pid == 0) {
      InstallInterruptCleanup();
      auto file = AtomicFile::Create((dir / "x.arrow").string());
      auto out_dir = AtomicDirectory::Create((dir / "report").string());
      if (!file.ok() || !out_dir.ok() || !(*file)->Write(std::string(1 << 20, 'x')).ok()) ::_exit(3);
      const char c = 'r';
      if (::write(ready[1], &c, 1) != 1) ::_exit(4);
      char never;
      [[maybe_unused]] const ssize_t n = ::read(hold[0], &never, 1);  // blocks: the parent never writes
      ::_exit(5);
    }
    ::close(ready[1]);
    char c = 0;
    ASSERT_EQ(::read(ready[0], &c, 1), 1) << "the child did not create its temps";
    EXPECT_EQ(Temps(dir), 2) << "the child's temps are not there to be removed";
    ASSERT_EQ(::kill(pid, sig), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == sig) << "signal " << sig << ": wait status " << status;
    EXPECT_EQ(Temps(dir), 0) << "signal " << sig << " left the temps";
    ::close(ready[0]);
    ::close(hold[0]);
    ::close(hold[1]);
    fs::remove_all(dir);
  }
}

}  // namespace
}  // namespace navidrive
