#include "util/output_path.h"

#include <fcntl.h>
#include <limits.h>  // PATH_MAX, NAME_MAX
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstring>
#include <filesystem>

#include "util/hash.h"

namespace navidrive {
namespace {

namespace fs = std::filesystem;

// Room a temp needs after its prefix: "<pid>-<n>", each up to 10 digits.
constexpr size_t kTempSuffixChars = 21;
// Symlinks followed before giving up, as the kernel's MAXSYMLINKS.
constexpr int kMaxSymlinks = 40;

bool ParseFd(std::string_view digits, int* fd) {
  if (digits.empty() || digits.size() > 9) return false;
  auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), *fd);
  return ec == std::errc() && end == digits.data() + digits.size();
}

// The descriptor that `path` names by itself (/dev/stdout, /dev/fd/N, /proc/self/fd/N), or -1.
int InheritedFd(std::string_view path) {
  if (path == "/dev/stdout") return 1;
  if (path == "/dev/stderr") return 2;
  const std::string own = "/proc/" + std::to_string(::getpid()) + "/fd/";
  int fd = -1;
  for (std::string_view prefix : {std::string_view("/dev/fd/"), std::string_view("/proc/self/fd/"),
                                  std::string_view(own)}) {
    if (path.substr(0, prefix.size()) == prefix && ParseFd(path.substr(prefix.size()), &fd)) return fd;
  }
  return -1;
}

Status CheckLengths(const std::string& path) {
  if (path.size() >= PATH_MAX) {
    return Status::InvalidArgument("output path '{}...' is {} characters long; the system's limit is {} (PATH_MAX)",
                                   path.substr(0, 60), path.size(), PATH_MAX - 1);
  }
  for (const fs::path& part : fs::path(path)) {
    const std::string name = part.string();
    if (name.size() > NAME_MAX) {
      return Status::InvalidArgument("output path {}: the name '{}...' is {} characters long; the system's limit for "
                                     "one name is {} (NAME_MAX)",
                                     path, name.substr(0, 60), name.size(), NAME_MAX);
    }
  }
  return Status::Ok();
}

// `path` with the symlinks of its last component followed, to the first name that is not a link
// (which may not exist yet: a dangling link's target is created, as a shell's `>` does).
Result<std::string> FollowLinks(const std::string& path) {
  std::string p = path;
  for (int hops = 0; hops <= kMaxSymlinks; ++hops) {
    struct stat st {};
    if (::lstat(p.c_str(), &st) != 0 || !S_ISLNK(st.st_mode)) return p;
    std::string target(PATH_MAX, '\0');
    const ssize_t n = ::readlink(p.c_str(), target.data(), target.size());
    if (n < 0) return Status::IOError("{}: cannot read the symlink: {}", p, std::strerror(errno));
    target.resize(static_cast<size_t>(n));
    const fs::path parent = fs::path(p).parent_path();
    p = (target.front() == '/' || parent.empty()) ? target : (parent / target).string();
  }
  return Status::IOError("{}: too many levels of symbolic links", path);
}

}  // namespace

Result<OutputPath> ResolveOutputPath(const std::string& path) {
  NAVI_RETURN_IF_ERROR(CheckLengths(path));
  OutputPath out;
  out.path = path;
  if (const int fd = InheritedFd(path); fd >= 0) {
    if (::fcntl(fd, F_GETFD) == -1) return Status::IOError("{}: descriptor {} is not open", path, fd);
    out.kind = OutputPath::Kind::kStream;
    out.inherited_fd = fd;
    return out;
  }
  NAVI_ASSIGN_OR_RETURN(out.path, FollowLinks(path));
  struct stat st {};
  if (::stat(out.path.c_str(), &st) != 0 || S_ISREG(st.st_mode)) return out;
  if (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode)) {
    out.kind = OutputPath::Kind::kStream;
    return out;
  }
  const char* what = S_ISDIR(st.st_mode) ? "a directory" : S_ISBLK(st.st_mode) ? "a block device" : "a socket";
  return Status::IOError("{}: is {}; an output is written to a file, a character device (/dev/null) or a FIFO", path,
                         what);
}

Result<std::string> ResolveOutputDirectory(const std::string& path) {
  NAVI_RETURN_IF_ERROR(CheckLengths(path));
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0 || !S_ISLNK(st.st_mode)) return path;
  if (::stat(path.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) return path;
  std::error_code ec;
  const fs::path real = fs::canonical(path, ec);
  if (ec) return path;
  return real.string();
}

std::string TempPrefix(std::string_view name) {
  static constexpr std::string_view kTag = ".tmp-";
  std::string prefix = "." + std::string(name) + std::string(kTag);
  if (prefix.size() + kTempSuffixChars <= NAME_MAX) return prefix;
  constexpr size_t kHashChars = 16;
  const size_t keep = NAME_MAX - kTempSuffixChars - kTag.size() - kHashChars - 2;
  return "." + std::string(name.substr(0, keep)) + "~" + HashBytes(name).substr(0, kHashChars) + std::string(kTag);
}

}  // namespace navidrive
