#include "clip/sample_tokens.h"

#include <fstream>
#include <sstream>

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

}  // namespace navidrive::clip
