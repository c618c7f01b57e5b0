#include "util/interrupt.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <filesystem>
#include <mutex>
#include <thread>
#include <vector>

namespace navidrive {
namespace {

std::mutex& TempsMutex() {
  static std::mutex m;
  return m;
}

std::vector<std::string>& Temps() {
  static std::vector<std::string> temps;
  return temps;
}

int wake_fds[2] = {-1, -1};

// Async-signal-safe: only hands the signal number to the cleanup thread.
void OnSignal(int sig) {
  const unsigned char c = static_cast<unsigned char>(sig);
  const int saved = errno;
  [[maybe_unused]] const ssize_t n = ::write(wake_fds[1], &c, 1);
  errno = saved;
}

[[noreturn]] void CleanUpAndDie(int sig) {
  {
    std::lock_guard<std::mutex> lock(TempsMutex());
    for (const std::string& path : Temps()) {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    }
    Temps().clear();
  }
  std::signal(sig, SIG_DFL);
  ::raise(sig);
  ::_exit(128 + sig);  // raise returns only if the signal is blocked in this thread
}

void WaitForSignal() {
  unsigned char c = 0;
  while (true) {
    const ssize_t n = ::read(wake_fds[0], &c, 1);
    if (n == 1) CleanUpAndDie(c);
    if (n < 0 && errno == EINTR) continue;
    return;
  }
}

}  // namespace

void InstallInterruptCleanup() {
  static std::once_flag once;
  std::call_once(once, [] {
    if (::pipe2(wake_fds, O_CLOEXEC) != 0) return;
    std::thread(WaitForSignal).detach();
    struct sigaction sa {};
    sa.sa_handler = OnSignal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESTART;
    for (int sig : {SIGINT, SIGTERM}) {
      struct sigaction old {};
      // A signal ignored by the parent (nohup, a shell's background job) stays ignored.
      if (::sigaction(sig, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;
      ::sigaction(sig, &sa, nullptr);
    }
  });
}

void RegisterTemp(const std::string& path) {
  std::lock_guard<std::mutex> lock(TempsMutex());
  Temps().push_back(path);
}

void UnregisterTemp(const std::string& path) {
  std::lock_guard<std::mutex> lock(TempsMutex());
  auto& temps = Temps();
  auto it = std::find(temps.begin(), temps.end(), path);
  if (it != temps.end()) temps.erase(it);
}

}  // namespace navidrive
