// The one way navidrive writes JSON: values built as nlohmann::ordered_json (keys in the order
// given), strings escaped by nlohmann, so a scene name or flag value holding quotes, backslashes
// or newlines still makes valid JSON. Shard params and the tools' stdout lines use the spaced
// layout Python's json.dumps writes ({"a": 1, "b": [2, 3]}).
#pragma once

#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace navidrive {

using Json = nlohmann::ordered_json;

// `value` with ", " and ": " between items. Floating-point numbers are written as the shortest
// decimal that reads back to the same double ("0.5", "30", "1e-05"); NaN and infinities, which
// JSON cannot hold, as null. Invalid UTF-8 in a string becomes U+FFFD.
std::string DumpSpaced(const Json& value);

// `value` with no spaces (nlohmann's own layout), invalid UTF-8 replaced as above.
std::string DumpCompact(const Json& value);

// Appends `s` as a JSON string literal, escaped as nlohmann escapes it (\" \\ \b \f \n \r \t, other
// control characters as \u00xx), for writers that stream many values (shard cat, the released
// record layout) without building a Json for each. The bytes of `s` pass through otherwise: the
// callers hold text the shard reader has checked to be UTF-8.
void AppendJsonString(std::string_view s, std::string* out);
// The same, as a string of its own with the quotes (a"b becomes "a\"b"), for a format argument.
std::string JsonQuoted(std::string_view s);

}  // namespace navidrive
