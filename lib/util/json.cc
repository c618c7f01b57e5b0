#include "util/json.h"

#include <cmath>

#include <fmt/format.h>

namespace navidrive {

namespace {

void AppendSpaced(const Json& v, std::string* out) {
  switch (v.type()) {
    case Json::value_t::object: {
      out->push_back('{');
      bool first = true;
      for (const auto& [key, item] : v.items()) {
        if (!first) *out += ", ";
        first = false;
        *out += Json(key).dump(-1, ' ', false, Json::error_handler_t::replace);
        *out += ": ";
        AppendSpaced(item, out);
      }
      out->push_back('}');
      return;
    }
    case Json::value_t::array: {
      out->push_back('[');
      for (size_t i = 0; i < v.size(); ++i) {
        if (i) *out += ", ";
        AppendSpaced(v[i], out);
      }
      out->push_back(']');
      return;
    }
    case Json::value_t::number_float: {
      const double d = v.get<double>();
      *out += std::isfinite(d) ? fmt::format("{}", d) : "null";
      return;
    }
    default:
      *out += v.dump(-1, ' ', false, Json::error_handler_t::replace);
  }
}

}  // namespace

std::string DumpSpaced(const Json& value) {
  std::string out;
  AppendSpaced(value, &out);
  return out;
}

std::string DumpCompact(const Json& value) { return value.dump(-1, ' ', false, Json::error_handler_t::replace); }

void AppendJsonString(std::string_view s, std::string* out) {
  out->push_back('"');
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    switch (c) {
      case '"': *out += "\\\""; break;
      case '\\': *out += "\\\\"; break;
      case '\b': *out += "\\b"; break;
      case '\f': *out += "\\f"; break;
      case '\n': *out += "\\n"; break;
      case '\r': *out += "\\r"; break;
      case '\t': *out += "\\t"; break;
      default:
        if (c < 0x20) {
          *out += fmt::format("\\u{:04x}", c);
        } else {
          out->push_back(ch);
        }
    }
  }
  out->push_back('"');
}

std::string JsonQuoted(std::string_view s) {
  std::string out;
  AppendJsonString(s, &out);
  return out;
}

}  // namespace navidrive
