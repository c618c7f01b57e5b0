// A list of sample tokens that picks which windows nusc-slice writes (--sample-tokens): one token
// per line, blank lines and lines starting with '#' skipped, surrounding whitespace ignored.
#pragma once

#include <string>
#include <unordered_set>

#include "util/status.h"

namespace navidrive::clip {

// Fails, naming the file and line, on an unreadable file, a line holding more than one word, a
// token listed twice, or a file that lists none.
Result<std::unordered_set<std::string>> ReadSampleTokens(const std::string& path);

}  // namespace navidrive::clip
