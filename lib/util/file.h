// File primitives every stage uses: read-only memory maps, and atomic outputs (temp file in the
// same directory, fsync, rename) so a killed stage never leaves a partial file under its final name.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "util/output_path.h"
#include "util/status.h"

namespace navidrive {

class MappedFile {
 public:
  static Result<std::unique_ptr<MappedFile>> Open(const std::string& path);
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;

  const uint8_t* data() const { return data_; }
  int64_t size() const { return size_; }
  const std::string& path() const { return path_; }
  std::string_view view() const { return {reinterpret_cast<const char*>(data_), static_cast<size_t>(size_)}; }

 private:
  MappedFile() = default;
  std::string path_;
  const uint8_t* data_ = nullptr;
  int64_t size_ = 0;
  void* map_ = nullptr;
};

// Buffered writer to `<dir>/.<name>.tmp-<pid>-<n>`; Commit() flushes, fsyncs, renames onto the
// final path and fsyncs the directory. Destroying an uncommitted AtomicFile deletes the temp file.
// The final path is resolved by ResolveOutputPath: a symlink's target is the file replaced, and a
// character device, FIFO or /dev/stdout is written directly (Commit() only flushes and closes).
class AtomicFile {
 public:
  static Result<std::unique_ptr<AtomicFile>> Create(const std::string& final_path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  Status Write(const void* data, int64_t size);
  Status Write(std::string_view s) { return Write(s.data(), static_cast<int64_t>(s.size())); }
  Status WriteZeros(int64_t count);
  int64_t position() const { return position_; }
  Status Commit();
  void Abandon();

  const std::string& final_path() const { return final_path_; }
  const std::string& temp_path() const { return temp_path_; }

 private:
  AtomicFile() = default;
  static Result<std::unique_ptr<AtomicFile>> OpenStream(const OutputPath& target);
  Status FlushBuffer();
  Status CloseStream();

  std::string final_path_;
  std::string temp_path_;
  int fd_ = -1;
  int64_t position_ = 0;
  std::unique_ptr<uint8_t[]> buffer_;
  int64_t buffered_ = 0;
  bool done_ = false;
  bool stream_ = false;  // a device or FIFO written as it is: no temp, no rename
};

// A path a tool was given, with the flag that named it, so a refusal can name both.
struct FlagPath {
  std::string flag;  // "--clips"
  std::string path;
  bool is_dir = false;  // an output directory: an input inside it would be replaced with it
};

// True when `a` and `b` name one file: the same (device, inode) when both exist, otherwise the same
// absolute path once symlinks, "." and ".." are resolved in the part that exists ("./c.arrow",
// "d/../c.arrow" and a symlink to c.arrow are all c.arrow).
bool SameFile(const std::string& a, const std::string& b);

// Refuses, before anything is written, an output that is the same file as an input or as another
// output (or, for an is_dir output, a directory holding an input): "--out ./c.arrow is the same
// file as --clips c.arrow". Empty paths are skipped. Usage error (InvalidArgument).
Status CheckOutputsDistinct(const std::vector<FlagPath>& outputs, const std::vector<FlagPath>& inputs);

// Removes the siblings `.<name>.tmp-<pid>` and `.<name>.tmp-<pid>-<n>` of `final_path` (files or
// directories) whose writer process is gone, as a killed run leaves them. A temp whose pid is alive is
// kept: it is another run's output in progress. Returns how many were removed; never fails (a
// temp that cannot be removed is only logged).
int RemoveStaleTemps(const std::string& final_path);

// A directory built under the temp name `<parent>/.<name>.tmp-<pid>` and put in place whole by
// Commit(): renamed onto a free final path, or exchanged with the directory already there
// (renameat2 RENAME_EXCHANGE; where the file system lacks it, the old one is renamed away first)
// whose content is then removed. Create() first removes the temps of killed runs
// (RemoveStaleTemps). Destroying an uncommitted AtomicDirectory removes its temp, so a failed run
// leaves nothing under either name. The parent directory must exist.
class AtomicDirectory {
 public:
  static Result<std::unique_ptr<AtomicDirectory>> Create(const std::string& final_path);
  ~AtomicDirectory();
  AtomicDirectory(const AtomicDirectory&) = delete;
  AtomicDirectory& operator=(const AtomicDirectory&) = delete;

  const std::string& path() const { return temp_path_; }  // where the content is written
  const std::string& final_path() const { return final_path_; }
  Status Commit();

 private:
  AtomicDirectory() = default;
  std::string final_path_;
  std::string temp_path_;
  bool done_ = false;
};

// Files that must appear together in one directory (driver-sft split's train_ / val_ shards,
// import-navidrive's four shards): written under path() and put in place by Commit() only once
// every one of them is written, so a failed or killed run leaves none of them under its final
// name. A `dir` that does not exist yet appears whole (the temp directory `.<dir>.tmp-<pid>` beside
// it is renamed); an existing `dir`, which may hold files and directories of its own, is replaced
// whole too: its own entries are hard-linked into the temp directory, which is then exchanged with
// it. (Where that cannot be done, e.g. `dir` is the working directory of the tool or of its shell,
// the set's files are renamed in one by one, a window of a few renames, and the log says why.)
// Create() makes the parent directories and removes the temps of killed runs; destroying an
// uncommitted set removes its temp directory.
class AtomicFileSet {
 public:
  static Result<std::unique_ptr<AtomicFileSet>> Create(const std::string& dir);
  const std::string& path() const { return temp_->path(); }  // the temp directory the set is written into
  // path()/name: where the file `name` of the set is written until Commit().
  std::string TempPath(const std::string& name) const;
  const std::string& dir() const { return temp_->final_path(); }
  Status Commit();

 private:
  AtomicFileSet() = default;
  std::unique_ptr<AtomicDirectory> temp_;
};

// Removes the file output `path` that this run wrote before it failed (a tool with two outputs
// whose second failed), so that a failed run leaves no output; a device, FIFO or /dev/stdout it
// wrote to is left alone, a symlink's target is what goes.
void RemoveWrittenOutput(const std::string& path);

Result<std::string> ReadFileToString(const std::string& path);
// Atomically replaces `path` with `content`.
Status WriteFileAtomic(const std::string& path, std::string_view content);

}  // namespace navidrive
