#include "pipeline/stage_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "util/logging.h"

namespace navidrive::pipeline {
namespace {

// The pid the holder wrote into the lock file ("?" before it has).
std::string HolderPid(int fd) {
  char buf[32] = {};
  const ssize_t n = ::pread(fd, buf, sizeof(buf) - 1, 0);
  std::string pid(buf, n > 0 ? static_cast<size_t>(n) : 0);
  while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
  return pid.empty() ? "?" : pid;
}

// Whether the locked descriptor is still the file at `path`: a holder removes the file before it
// unlocks, so a waiter that got the lock of a removed file must take the new one.
bool StillThere(int fd, const std::string& path) {
  struct stat held {}, named {};
  return ::fstat(fd, &held) == 0 && ::stat(path.c_str(), &named) == 0 && held.st_dev == named.st_dev &&
         held.st_ino == named.st_ino;
}

}  // namespace

Result<std::unique_ptr<StageLock>> StageLock::Acquire(const std::string& manifest_path, const std::string& stage,
                                                      bool wait) {
  std::unique_ptr<StageLock> lock(new StageLock());
  lock->path_ = LockPath(manifest_path);
  while (true) {
    const int fd = ::open(lock->path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) return Status::IOError("{}: cannot open the stage lock: {}", lock->path_, std::strerror(errno));
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      if (errno != EWOULDBLOCK) {
        ::close(fd);
        return Status::IOError("{}: cannot lock: {}", lock->path_, std::strerror(errno));
      }
      const std::string holder = HolderPid(fd);
      if (!wait) {
        ::close(fd);
        return Status(StatusCode::kAborted,
                      fmt::format("stage {}: another navi-stage (pid {}) is running it: {} is locked (--no-wait)", stage,
                                  holder, lock->path_));
      }
      log::Info("stage {}: waiting for navi-stage pid {}, which holds {}", stage, holder, lock->path_);
      while (::flock(fd, LOCK_EX) != 0) {
        if (errno != EINTR) {
          ::close(fd);
          return Status::IOError("{}: cannot lock: {}", lock->path_, std::strerror(errno));
        }
      }
    }
    if (!StillThere(fd, lock->path_)) {
      ::close(fd);
      continue;
    }
    const std::string pid = std::to_string(::getpid()) + "\n";
    if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
      log::Warn("{}: cannot write this process's pid into the lock file: {}", lock->path_, std::strerror(errno));
    }
    lock->fd_ = fd;
    return lock;
  }
}

StageLock::~StageLock() {
  if (fd_ < 0) return;
  ::unlink(path_.c_str());  // before the unlock: a waiter then finds the file gone and makes a new one
  ::close(fd_);
}

}  // namespace navidrive::pipeline
