#include "clip/sample_tokens.h"

#include <algorithm>
#include <fstream>
#include <sstream>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "util/logging.h"

namespace navidrive::clip {

Result<std::unordered_set<std::string>> ReadSampleTokens(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Status::IOError("{}: cannot read the sample token list", path);
  std::unordered_set<std::string> tokens;
  std::string line;
  for (int64_t number = 1; std::getline(in, line); ++number) {
    std::istringstream words(line);
    std::string token, extra;
    if (!(words >> token) || token[0] == '#') continue;
    if (words >> extra) {
      return Status::InvalidData("{}:{}: expected one sample token per line, found '{}' after '{}'", path, number,
                                 extra, token);
    }
    if (!tokens.insert(token).second) return Status::InvalidData("{}:{}: sample token {} listed twice", path, number, token);
  }
  if (in.bad()) return Status::IOError("{}: read failed", path);
  if (tokens.empty()) return Status::InvalidData("{}: lists no sample token", path);
  return tokens;
}

Result<SampleTokenFilter> SampleTokenFilter::Open(const std::string& path) {
  SampleTokenFilter f;
  f.path_ = path;
  NAVI_ASSIGN_OR_RETURN(f.listed_, ReadSampleTokens(path));
  return f;
}

bool SampleTokenFilter::Keep(std::string_view token) {
  std::string t(token);
  if (!listed_.count(t)) return false;
  found_.insert(std::move(t));
  return true;
}

void SampleTokenFilter::LogNotFound(int num_past, int num_future) const {
  if (not_found() == 0) return;
  const auto level = found_.empty() ? log::Level::kWarning : log::Level::kInfo;
  if (log::GetLevel() > level) return;
  std::vector<std::string> missing;
  for (const std::string& t : listed_) {
    if (!found_.count(t)) missing.push_back(t);
  }
  std::sort(missing.begin(), missing.end());
  missing.resize(std::min<size_t>(missing.size(), 5));
  log::Write(level, fmt::format("{}: {} of its {} sample tokens are no window's current keyframe here (samples of "
                                "other scenes, or keyframes without {} past and {} future keyframes in their "
                                "scene), e.g. {}",
                                path_, not_found(), listed(), num_past, num_future, fmt::join(missing, ", ")));
}

}  // namespace navidrive::clip
