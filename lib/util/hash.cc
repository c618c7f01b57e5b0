#include "util/hash.h"

#define XXH_INLINE_ALL
#include <xxhash.h>

#include <fmt/core.h>

#include "util/file.h"

namespace navidrive {
namespace {
std::string ToHex(XXH128_hash_t h) { return fmt::format("{:016x}{:016x}", h.high64, h.low64); }
}  // namespace

struct Hasher::State {
  XXH3_state_t xxh;
};

Hasher::Hasher() : state_(std::make_unique<State>()) { XXH3_128bits_reset(&state_->xxh); }
Hasher::~Hasher() = default;
void Hasher::Update(std::string_view bytes) { XXH3_128bits_update(&state_->xxh, bytes.data(), bytes.size()); }
std::string Hasher::HexDigest() const { return ToHex(XXH3_128bits_digest(&state_->xxh)); }

std::string HashBytes(std::string_view bytes) { return ToHex(XXH3_128bits(bytes.data(), bytes.size())); }

uint64_t Hash64(std::string_view bytes) { return XXH3_64bits(bytes.data(), bytes.size()); }

Result<std::string> HashFile(const std::string& path) {
  NAVI_ASSIGN_OR_RETURN(auto file, MappedFile::Open(path));
  return HashBytes(file->view());
}

}  // namespace navidrive
