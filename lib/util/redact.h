// Credentials in a URL given on the command line (navi-gen's --endpoint): "http://user:pass@host"
// and "?key=...", "&token=..." query values. The URL with them replaced is what is logged, put in
// errors and stored; the secrets themselves are removed from whatever a server sends back.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace navidrive {

inline constexpr std::string_view kRedacted = "[redacted]";

// `url` with its userinfo ("user:pass@") and the values of its credential query parameters (key,
// api_key, apikey, token, access_token, password, secret, sig, signature) replaced by [redacted].
// Text that is not a URL ("scheme://...") is returned as it is.
std::string RedactUrl(std::string_view url);

// The secrets RedactUrl hides: the userinfo's password (or its user, without one) and the
// credential parameters' values, each at least 4 characters (shorter ones are not searched for in
// other text, where they would match at random).
std::vector<std::string> UrlSecrets(std::string_view url);

// Every occurrence of each of `secrets` in `text` replaced by [redacted].
void RedactSecrets(const std::vector<std::string>& secrets, std::string* text);

}  // namespace navidrive
