// Content hashes for shard metadata, pipeline manifests and caches: XXH3-128 (libxxhash), as
// 32 lowercase hex digits. Not a cryptographic hash: it identifies content, it does not defend it.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "util/status.h"

namespace navidrive {

std::string HashBytes(std::string_view bytes);
// XXH3-64 of `bytes`: the same number on every platform and library (unlike std::hash), for
// deriving seeds from names and tokens.
uint64_t Hash64(std::string_view bytes);
Result<std::string> HashFile(const std::string& path);

class Hasher {
 public:
  Hasher();
  ~Hasher();
  Hasher(const Hasher&) = delete;
  Hasher& operator=(const Hasher&) = delete;
  void Update(std::string_view bytes);
  std::string HexDigest() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace navidrive
