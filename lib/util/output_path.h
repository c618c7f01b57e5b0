// What an output path given on the command line really names, decided once for every writer
// (AtomicFile, AtomicDirectory): a regular file to replace atomically (through any symlinks, so
// the link stays and its target gets the new bytes), or a stream (a character device such as
// /dev/null, a FIFO, /dev/stdout, /dev/fd/N) that is written as it is and never replaced.
#pragma once

#include <string>
#include <string_view>

#include "util/status.h"

namespace navidrive {

struct OutputPath {
  enum class Kind { kFile, kStream };
  Kind kind = Kind::kFile;
  // kFile: the name to replace, symlinks of the last component followed. kStream: as given.
  std::string path;
  // kStream only: the descriptor it already is (/dev/stdout: 1, /dev/fd/3: 3), or -1 to open `path`.
  int inherited_fd = -1;
};

// Refuses (InvalidArgument) a path of PATH_MAX characters or more and a component over NAME_MAX,
// naming the length and the limit; refuses (IOError) a directory, a block device or a socket
// where a file is to be written.
Result<OutputPath> ResolveOutputPath(const std::string& path);

// Like ResolveOutputPath for an output directory: a symlink to a directory resolves to that
// directory (replaced whole, the link kept); anything else is returned as given. The same length
// checks.
Result<std::string> ResolveOutputDirectory(const std::string& path);

// The prefix `.<name>.tmp-` of the temps of the output `name`, shortened (the start of the name and
// a hash of all of it) where the temp `<prefix><pid>-<n>` would not fit in NAME_MAX.
std::string TempPrefix(std::string_view name);

}  // namespace navidrive
