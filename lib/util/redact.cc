#include "util/redact.h"

#include <algorithm>
#include <cctype>

namespace navidrive {
namespace {

struct UrlParts {
  size_t userinfo_begin = std::string_view::npos, userinfo_end = 0;  // [begin, end) before '@'
  std::vector<std::pair<size_t, size_t>> secret_values;               // [begin, end) of query values
};

bool IsCredentialName(std::string_view name) {
  std::string lower(name);
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  for (std::string_view n : {"key", "api_key", "apikey", "api-key", "token", "access_token", "auth", "password",
                             "secret", "sig", "signature"}) {
    if (lower == n) return true;
  }
  return false;
}

// Where the credentials of `url` lie; none when it has no "scheme://".
UrlParts Parse(std::string_view url) {
  UrlParts parts;
  const size_t scheme = url.find("://");
  if (scheme == std::string_view::npos) return parts;
  const size_t authority = scheme + 3;
  const size_t authority_end = std::min(url.find_first_of("/?#", authority), url.size());
  const size_t at = url.rfind('@', authority_end - 1);
  if (at != std::string_view::npos && at >= authority && at < authority_end) {
    parts.userinfo_begin = authority;
    parts.userinfo_end = at;
  }
  const size_t query = url.find('?', authority_end);
  if (query == std::string_view::npos) return parts;
  const size_t query_end = std::min(url.find('#', query), url.size());
  for (size_t p = query + 1; p < query_end;) {
    const size_t end = std::min(url.find('&', p), query_end);
    const size_t eq = url.find('=', p);
    if (eq != std::string_view::npos && eq < end && IsCredentialName(url.substr(p, eq - p)) && eq + 1 < end) {
      parts.secret_values.emplace_back(eq + 1, end);
    }
    p = end + 1;
  }
  return parts;
}

}  // namespace

std::string RedactUrl(std::string_view url) {
  const UrlParts parts = Parse(url);
  std::vector<std::pair<size_t, size_t>> spans = parts.secret_values;
  if (parts.userinfo_begin != std::string_view::npos) spans.emplace_back(parts.userinfo_begin, parts.userinfo_end);
  std::sort(spans.begin(), spans.end());
  std::string out;
  size_t at = 0;
  for (const auto& [begin, end] : spans) {
    out.append(url.substr(at, begin - at));
    out.append(kRedacted);
    at = end;
  }
  out.append(url.substr(at));
  return out;
}

std::vector<std::string> UrlSecrets(std::string_view url) {
  constexpr size_t kMinSecretChars = 4;
  const UrlParts parts = Parse(url);
  std::vector<std::string> secrets;
  if (parts.userinfo_begin != std::string_view::npos) {
    const std::string_view info = url.substr(parts.userinfo_begin, parts.userinfo_end - parts.userinfo_begin);
    const size_t colon = info.find(':');
    secrets.emplace_back(colon == std::string_view::npos ? info : info.substr(colon + 1));
  }
  for (const auto& [begin, end] : parts.secret_values) secrets.emplace_back(url.substr(begin, end - begin));
  std::erase_if(secrets, [](const std::string& s) { return s.size() < kMinSecretChars; });
  return secrets;
}

void RedactSecrets(const std::vector<std::string>& secrets, std::string* text) {
  for (const std::string& secret : secrets) {
    if (secret.empty()) continue;
    for (size_t at = text->find(secret); at != std::string::npos; at = text->find(secret, at + kRedacted.size())) {
      text->replace(at, secret.size(), kRedacted);
    }
  }
}

}  // namespace navidrive
