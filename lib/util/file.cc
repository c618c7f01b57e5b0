#include "util/file.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>  // renameat2, RENAME_EXCHANGE (glibc >= 2.28)
#include <cstring>
#include <filesystem>

#include "util/interrupt.h"
#include "util/logging.h"
#include "util/output_path.h"

namespace navidrive {
namespace {
constexpr int64_t kWriteBufferBytes = 1 << 20;

std::string ErrnoText() { return std::strerror(errno); }

Status WriteAll(int fd, const uint8_t* data, int64_t size, const std::string& path) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, static_cast<size_t>(size));
    if (n < 0) {
      if (errno == EINTR) continue;
      return Status::IOError("{}: write failed: {}", path, ErrnoText());
    }
    data += n;
    size -= n;
  }
  return Status::Ok();
}
}  // namespace

Result<std::unique_ptr<MappedFile>> MappedFile::Open(const std::string& path) {
  // O_NONBLOCK: a FIFO with no writer would block open() for ever; it is refused below instead.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    if (errno == ENOENT) return Status::NotFound("{}: no such file", path);
    return Status::IOError("{}: cannot open: {}", path, ErrnoText());
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    ::close(fd);
    return Status::IOError("{}: cannot stat: {}", path, ErrnoText());
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    if (S_ISFIFO(st.st_mode)) {
      return Status::IOError("{}: is a FIFO (named pipe); an input must be a regular file (save the stream to a file)",
                             path);
    }
    return Status::IOError("{}: {}; an input must be a regular file", path,
                           S_ISDIR(st.st_mode) ? "is a directory" : "not a regular file");
  }
  std::unique_ptr<MappedFile> file(new MappedFile());
  file->path_ = path;
  file->size_ = st.st_size;
  if (st.st_size > 0) {
    void* map = ::mmap(nullptr, static_cast<size_t>(st.st_size), PROT_READ, MAP_PRIVATE, fd, 0);
    if (map == MAP_FAILED) {
      ::close(fd);
      return Status::IOError("{}: mmap failed: {}", path, ErrnoText());
    }
    file->map_ = map;
    file->data_ = static_cast<const uint8_t*>(map);
  }
  ::close(fd);
  return file;
}

MappedFile::~MappedFile() {
  if (map_ != nullptr) ::munmap(map_, static_cast<size_t>(size_));
}

Result<std::unique_ptr<AtomicFile>> AtomicFile::Create(const std::string& final_path) {
  const std::filesystem::path given(final_path);
  if (given.filename().empty()) return Status::InvalidArgument("output path '{}' names no file", final_path);
  NAVI_ASSIGN_OR_RETURN(const OutputPath target, ResolveOutputPath(final_path));
  if (target.kind == OutputPath::Kind::kStream) return OpenStream(target);
  static std::atomic<int> counter{0};
  const std::filesystem::path final_fs(target.path);
  const std::filesystem::path dir = final_fs.has_parent_path() ? final_fs.parent_path() : ".";
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) {
    const bool exists = std::filesystem::exists(dir, ec);
    return Status::IOError("{}: output directory '{}' {}", final_path, dir.string(),
                           exists ? "is not a directory" : "does not exist");
  }
  RemoveStaleTemps(target.path);
  std::unique_ptr<AtomicFile> file(new AtomicFile());
  file->final_path_ = target.path;
  file->temp_path_ = (dir / (TempPrefix(final_fs.filename().string()) + std::to_string(::getpid()) + "-" +
                             std::to_string(counter.fetch_add(1))))
                         .string();
  file->fd_ = ::open(file->temp_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (file->fd_ < 0) return Status::IOError("{}: cannot create temp file: {}", file->temp_path_, ErrnoText());
  RegisterTemp(file->temp_path_);
  file->buffer_ = std::make_unique<uint8_t[]>(kWriteBufferBytes);
  return file;
}

Result<std::unique_ptr<AtomicFile>> AtomicFile::OpenStream(const OutputPath& target) {
  std::unique_ptr<AtomicFile> file(new AtomicFile());
  file->final_path_ = target.path;
  file->temp_path_ = target.path;
  file->stream_ = true;
  file->fd_ = target.inherited_fd >= 0 ? ::fcntl(target.inherited_fd, F_DUPFD_CLOEXEC, 0)
                                       : ::open(target.path.c_str(), O_WRONLY | O_NOCTTY | O_CLOEXEC);
  if (file->fd_ < 0) return Status::IOError("{}: cannot open for writing: {}", target.path, ErrnoText());
  file->buffer_ = std::make_unique<uint8_t[]>(kWriteBufferBytes);
  return file;
}

AtomicFile::~AtomicFile() { Abandon(); }

void AtomicFile::Abandon() {
  if (done_) return;
  done_ = true;
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  if (stream_) return;
  ::unlink(temp_path_.c_str());
  UnregisterTemp(temp_path_);
}

Status AtomicFile::FlushBuffer() {
  if (buffered_ == 0) return Status::Ok();
  NAVI_RETURN_IF_ERROR(WriteAll(fd_, buffer_.get(), buffered_, temp_path_));
  buffered_ = 0;
  return Status::Ok();
}

Status AtomicFile::Write(const void* data, int64_t size) {
  if (done_) return Status::Internal("{}: write after commit", final_path_);
  const auto* bytes = static_cast<const uint8_t*>(data);
  position_ += size;
  if (buffered_ + size <= kWriteBufferBytes) {
    if (size > 0) std::memcpy(buffer_.get() + buffered_, bytes, static_cast<size_t>(size));
    buffered_ += size;
    return Status::Ok();
  }
  NAVI_RETURN_IF_ERROR(FlushBuffer());
  if (size >= kWriteBufferBytes) return WriteAll(fd_, bytes, size, temp_path_);
  std::memcpy(buffer_.get(), bytes, static_cast<size_t>(size));
  buffered_ = size;
  return Status::Ok();
}

Status AtomicFile::WriteZeros(int64_t count) {
  static const uint8_t kZeros[64] = {};
  while (count > 0) {
    const int64_t n = std::min<int64_t>(count, sizeof(kZeros));
    NAVI_RETURN_IF_ERROR(Write(kZeros, n));
    count -= n;
  }
  return Status::Ok();
}

Status AtomicFile::Commit() {
  if (done_) return Status::Internal("{}: committed twice", final_path_);
  NAVI_RETURN_IF_ERROR(FlushBuffer());
  if (stream_) return CloseStream();
  if (::fsync(fd_) != 0) return Status::IOError("{}: fsync failed: {}", temp_path_, ErrnoText());
  if (::close(fd_) != 0) {
    fd_ = -1;
    return Status::IOError("{}: close failed: {}", temp_path_, ErrnoText());
  }
  fd_ = -1;
  if (::rename(temp_path_.c_str(), final_path_.c_str()) != 0) {
    return Status::IOError("{}: rename from {} failed: {}", final_path_, temp_path_, ErrnoText());
  }
  done_ = true;
  UnregisterTemp(temp_path_);
  const std::filesystem::path final_fs(final_path_);
  const std::string dir = final_fs.has_parent_path() ? final_fs.parent_path().string() : ".";
  const int dir_fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd >= 0) {
    ::fsync(dir_fd);  // durability of the rename; failure here cannot un-rename, so it is not an error
    ::close(dir_fd);
  }
  return Status::Ok();
}

Status AtomicFile::CloseStream() {
  done_ = true;
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) return Status::IOError("{}: close failed: {}", final_path_, ErrnoText());
  return Status::Ok();
}

void RemoveWrittenOutput(const std::string& path) {
  const Result<OutputPath> target = ResolveOutputPath(path);
  if (!target.ok() || target->kind != OutputPath::Kind::kFile) return;
  if (::unlink(target->path.c_str()) == 0) log::Info("removed {}: the run that wrote it failed", path);
}

Result<std::string> ReadFileToString(const std::string& path) {
  NAVI_ASSIGN_OR_RETURN(auto file, MappedFile::Open(path));
  return std::string(file->view());
}

Status WriteFileAtomic(const std::string& path, std::string_view content) {
  NAVI_ASSIGN_OR_RETURN(auto file, AtomicFile::Create(path));
  NAVI_RETURN_IF_ERROR(file->Write(content));
  return file->Commit();
}

namespace {

// The absolute path with symlinks, "." and ".." resolved as far as it exists.
std::filesystem::path ResolvedPath(const std::string& path) {
  std::error_code ec;
  std::filesystem::path p = std::filesystem::weakly_canonical(std::filesystem::absolute(path, ec), ec);
  if (ec) p = std::filesystem::absolute(path, ec).lexically_normal();
  return p;
}

// True when `path` lies under the existing directory `dir`.
bool IsInside(const std::string& path, const std::string& dir) {
  const std::filesystem::path d = ResolvedPath(dir), p = ResolvedPath(path);
  auto [d_end, p_at] = std::mismatch(d.begin(), d.end(), p.begin(), p.end());
  return d_end == d.end() && p_at != p.end();
}

bool IsAlive(long pid) {
  std::error_code ec;
  return std::filesystem::exists("/proc/" + std::to_string(pid), ec) || ec;
}

// The pid of a sibling temp `.<name>.tmp-<pid>[-<n>]` of the file named `name`, or -1.
long TempOwnerPid(std::string_view sibling, std::string_view name) {
  const std::string prefix = TempPrefix(name);
  if (sibling.substr(0, prefix.size()) != prefix) return -1;
  std::string_view rest = sibling.substr(prefix.size());
  const size_t dash = rest.find('-');
  std::string_view pid = rest.substr(0, dash);
  std::string_view counter = dash == std::string_view::npos ? std::string_view() : rest.substr(dash + 1);
  auto digits = [](std::string_view t) { return !t.empty() && t.find_first_not_of("0123456789") == t.npos; };
  if (!digits(pid) || pid.size() > 9 || (dash != std::string_view::npos && !digits(counter))) return -1;
  return std::stol(std::string(pid));
}

}  // namespace

bool SameFile(const std::string& a, const std::string& b) {
  struct stat sa {}, sb {};
  if (::stat(a.c_str(), &sa) == 0 && ::stat(b.c_str(), &sb) == 0) {
    return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
  }
  return ResolvedPath(a) == ResolvedPath(b);
}

Status CheckOutputsDistinct(const std::vector<FlagPath>& outputs, const std::vector<FlagPath>& inputs) {
  for (size_t i = 0; i < outputs.size(); ++i) {
    const FlagPath& out = outputs[i];
    if (out.path.empty()) continue;
    for (const FlagPath& in : inputs) {
      if (in.path.empty()) continue;
      if (SameFile(out.path, in.path)) {
        return Status::InvalidArgument("{} {} is the same file as {} {}: writing it would destroy the input", out.flag,
                                       out.path, in.flag, in.path);
      }
      if (out.is_dir && IsInside(in.path, out.path)) {
        return Status::InvalidArgument("{} {} contains {} {}: writing it would destroy the input", out.flag, out.path,
                                       in.flag, in.path);
      }
    }
    for (size_t j = 0; j < i; ++j) {
      if (!outputs[j].path.empty() && SameFile(out.path, outputs[j].path)) {
        return Status::InvalidArgument("{} {} is the same file as {} {}: one output would replace the other", out.flag,
                                       out.path, outputs[j].flag, outputs[j].path);
      }
    }
  }
  return Status::Ok();
}

int RemoveStaleTemps(const std::string& final_path) {
  namespace fs = std::filesystem;
  const fs::path final_fs(final_path);
  const std::string name = final_fs.filename().string();
  if (name.empty()) return 0;
  const fs::path dir = final_fs.has_parent_path() ? final_fs.parent_path() : fs::path(".");
  std::error_code ec;
  std::vector<fs::path> stale;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const long pid = TempOwnerPid(it->path().filename().string(), name);
    if (pid > 0 && pid != ::getpid() && !IsAlive(pid)) stale.push_back(it->path());
  }
  int removed = 0;
  for (const fs::path& p : stale) {
    std::error_code rm;
    fs::remove_all(p, rm);
    if (rm) {
      log::Warn("{}: cannot remove the temp a killed run left: {}", p.string(), rm.message());
    } else {
      log::Info("removed {}, left by a run that was killed", p.string());
      ++removed;
    }
  }
  return removed;
}

namespace {

// `path` without trailing separators ("out/" -> "out"; "/" stays).
std::string WithoutTrailingSlash(std::string path) {
  while (path.size() > 1 && path.back() == '/') path.pop_back();
  return path;
}

void SyncDirectory(const std::filesystem::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  ::fsync(fd);  // durability of a rename; a failure cannot undo it, so it is not an error
  ::close(fd);
}

}  // namespace

Result<std::unique_ptr<AtomicDirectory>> AtomicDirectory::Create(const std::string& final_path) {
  namespace fs = std::filesystem;
  NAVI_ASSIGN_OR_RETURN(const std::string resolved, ResolveOutputDirectory(WithoutTrailingSlash(final_path)));
  const fs::path final_fs(resolved);
  const std::string name = final_fs.filename().string();
  if (name.empty() || name == "." || name == "..") {
    return Status::InvalidArgument("output directory '{}': name the directory itself, not '.', '..' or '/'",
                                   final_path);
  }
  const fs::path parent = final_fs.has_parent_path() ? final_fs.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(parent, ec)) {
    return Status::IOError("{}: parent directory '{}' does not exist", final_path, parent.string());
  }
  if (fs::exists(fs::symlink_status(final_fs, ec)) && !fs::is_directory(final_fs, ec)) {
    return Status::IOError("{}: exists and is not a directory", final_path);
  }
  RemoveStaleTemps(final_fs.string());
  std::unique_ptr<AtomicDirectory> dir(new AtomicDirectory());
  dir->final_path_ = final_fs.string();
  dir->temp_path_ = (parent / (TempPrefix(name) + std::to_string(::getpid()))).string();
  fs::remove_all(dir->temp_path_, ec);
  if (!fs::create_directory(dir->temp_path_, ec)) {
    return Status::IOError("{}: cannot create temp directory {}: {}", final_path, dir->temp_path_,
                           ec ? ec.message() : "it exists");
  }
  RegisterTemp(dir->temp_path_);
  return dir;
}

AtomicDirectory::~AtomicDirectory() {
  if (!done_) {
    std::error_code ec;
    std::filesystem::remove_all(temp_path_, ec);
  }
  UnregisterTemp(temp_path_);
}

Status AtomicDirectory::Commit() {
  namespace fs = std::filesystem;
  if (done_) return Status::Internal("{}: committed twice", final_path_);
  std::error_code ec;
  const fs::path final_fs(final_path_);
  if (!fs::exists(fs::symlink_status(final_fs, ec))) {
    if (::rename(temp_path_.c_str(), final_path_.c_str()) != 0) {
      return Status::IOError("{}: rename from {} failed: {}", final_path_, temp_path_, ErrnoText());
    }
    done_ = true;
  } else if (::renameat2(AT_FDCWD, temp_path_.c_str(), AT_FDCWD, final_path_.c_str(), RENAME_EXCHANGE) == 0) {
    done_ = true;  // the temp name now holds the old directory
    fs::remove_all(temp_path_, ec);
  } else {
    if (errno != EINVAL && errno != ENOSYS && errno != ENOTSUP) {
      return Status::IOError("{}: exchange with {} failed: {}", final_path_, temp_path_, ErrnoText());
    }
    // No atomic exchange here: the old one moves to a name RemoveStaleTemps knows, then the new one in.
    const std::string old_path = temp_path_ + "-1";
    fs::remove_all(old_path, ec);
    if (::rename(final_path_.c_str(), old_path.c_str()) != 0) {
      return Status::IOError("{}: cannot move the old directory away to {}: {}", final_path_, old_path, ErrnoText());
    }
    if (::rename(temp_path_.c_str(), final_path_.c_str()) != 0) {
      const std::string why = ErrnoText();
      ::rename(old_path.c_str(), final_path_.c_str());
      return Status::IOError("{}: rename from {} failed: {}", final_path_, temp_path_, why);
    }
    done_ = true;
    fs::remove_all(old_path, ec);
  }
  SyncDirectory(final_fs.has_parent_path() ? final_fs.parent_path() : fs::path("."));
  return Status::Ok();
}

Result<std::unique_ptr<AtomicFileSet>> AtomicFileSet::Create(const std::string& dir) {
  namespace fs = std::filesystem;
  // checked before its parents are made
  if (const auto checked = ResolveOutputDirectory(dir); !checked.ok()) return checked.status();
  fs::path final_fs(WithoutTrailingSlash(dir));
  const std::string name = final_fs.filename().string();
  // "--out-dir ." is a directory with a name too (the temp must be a sibling of it).
  if (name == "." || name == "..") final_fs = WithoutTrailingSlash(fs::absolute(final_fs).lexically_normal().string());
  std::error_code ec;
  if (final_fs.has_parent_path()) fs::create_directories(final_fs.parent_path(), ec);
  if (ec) return Status::IOError("{}: cannot create its parent directory: {}", dir, ec.message());
  std::unique_ptr<AtomicFileSet> set(new AtomicFileSet());
  NAVI_ASSIGN_OR_RETURN(set->temp_, AtomicDirectory::Create(final_fs.string()));
  return set;
}

std::string AtomicFileSet::TempPath(const std::string& name) const {
  return (std::filesystem::path(temp_->path()) / name).string();
}

namespace {

namespace fs = std::filesystem;

// Whether `dir` is the working directory of this process or of its parent (the shell it was run
// from): exchanged for a new directory, it would leave them in a removed one.
bool IsWorkingDirectory(const fs::path& dir) {
  struct stat d {}, w {};
  if (::stat(dir.c_str(), &d) != 0) return false;
  for (const std::string& cwd : {std::string("."), "/proc/" + std::to_string(::getppid()) + "/cwd"}) {
    if (::stat(cwd.c_str(), &w) == 0 && w.st_dev == d.st_dev && w.st_ino == d.st_ino) return true;
  }
  return false;
}

// Fills `to` with hard links to everything under `from` (directories made, symlinks copied) but
// the top-level names in `skip`: the rest of the directory, to go along when `to` replaces it.
// False, with `why`, where that cannot be done (a special file, another file system inside).
bool LinkTree(const fs::path& from, const fs::path& to, const std::vector<std::string>& skip, std::string* why) {
  std::error_code ec;
  for (fs::recursive_directory_iterator it(from, ec), end; !ec && it != end; it.increment(ec)) {
    const fs::path rel = it->path().lexically_relative(from);  // fs::relative would follow symlinks
    if (std::find(skip.begin(), skip.end(), rel.begin()->string()) != skip.end()) {
      it.disable_recursion_pending();
      continue;
    }
    const fs::file_status st = it->symlink_status(ec);
    if (ec) break;
    if (fs::is_symlink(st)) {
      fs::copy_symlink(it->path(), to / rel, ec);
    } else if (fs::is_directory(st)) {
      fs::create_directory(to / rel, ec);
    } else if (fs::is_regular_file(st)) {
      fs::create_hard_link(it->path(), to / rel, ec);
    } else {
      *why = it->path().string() + " is neither a file, a directory nor a symlink";
      return false;
    }
    if (ec) break;
  }
  if (ec) *why = ec.message();
  return !ec;
}

}  // namespace

Status AtomicFileSet::Commit() {
  std::error_code ec;
  const fs::path final_dir(temp_->final_path());
  if (!fs::exists(fs::symlink_status(final_dir, ec))) return temp_->Commit();
  std::vector<fs::path> files;
  for (fs::directory_iterator it(temp_->path(), ec), end; !ec && it != end; it.increment(ec)) {
    files.push_back(it->path());
  }
  if (ec) return Status::IOError("{}: cannot list: {}", temp_->path(), ec.message());
  std::sort(files.begin(), files.end());
  std::vector<std::string> names;
  for (const fs::path& f : files) names.push_back(f.filename().string());
  // The directory's own files join the set by hard links, and the new directory replaces the old
  // in one exchange: a kill leaves the old set or the new, never a mix.
  std::string why = "it is the working directory of this process or of the shell";
  if (!IsWorkingDirectory(final_dir) && LinkTree(final_dir, temp_->path(), names, &why)) return temp_->Commit();
  std::vector<fs::path> linked;  // what LinkTree made before it stopped: not part of the set
  for (fs::directory_iterator it(temp_->path(), ec), end; !ec && it != end; it.increment(ec)) {
    if (std::find(names.begin(), names.end(), it->path().filename().string()) == names.end()) linked.push_back(*it);
  }
  for (const fs::path& p : linked) fs::remove_all(p, ec);
  log::Info("{}: {}: the set's files are renamed into it one by one", final_dir.string(), why);
  for (const fs::path& from : files) {
    const fs::path to = final_dir / from.filename();
    if (::rename(from.c_str(), to.c_str()) != 0) {
      return Status::IOError("{}: rename from {} failed: {}", to.string(), from.string(), ErrnoText());
    }
  }
  SyncDirectory(final_dir);
  fs::remove(temp_->path(), ec);  // emptied; were it left, temp_ would remove it when destroyed
  return Status::Ok();
}

}  // namespace navidrive
