// A list of sample tokens that picks which windows nusc-slice writes (--sample-tokens): one token
// per line, blank lines and lines starting with '#' skipped, surrounding whitespace ignored.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <unordered_set>

#include "util/status.h"

namespace navidrive::clip {

// Fails, naming the file and line, on an unreadable file, a line holding more than one word, a
// token listed twice, or a file that lists none.
Result<std::unordered_set<std::string>> ReadSampleTokens(const std::string& path);

// The windows a list keeps, and the listed tokens that no window had.
class SampleTokenFilter {
 public:
  static Result<SampleTokenFilter> Open(const std::string& path);

  // Whether the window whose current keyframe is `token` is listed (then remembered as found).
  bool Keep(std::string_view token);
  int64_t listed() const { return static_cast<int64_t>(listed_.size()); }
  int64_t not_found() const { return listed() - static_cast<int64_t>(found_.size()); }
  // The tokens not found, the first named: info (a list may span splits), a warning when none was.
  void LogNotFound(int num_past, int num_future) const;

 private:
  std::string path_;
  std::unordered_set<std::string> listed_, found_;
};

}  // namespace navidrive::clip
