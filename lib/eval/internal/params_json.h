// The params text of a shard's metadata: a flat JSON object laid out as eval-l2 has always stamped
// it ({"key": value, "key": value}, a whole float without ".0"), so the shards' bytes stay the
// same while keys and strings go through nlohmann's escaping.
#pragma once

#include <string>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace navidrive::eval {

inline std::string ParamsJsonText(const nlohmann::ordered_json& flat_object) {
  std::string text = "{";
  for (const auto& [key, value] : flat_object.items()) {
    if (text.size() > 1) text += ", ";
    text += nlohmann::ordered_json(key).dump() + ": ";
    text += value.is_number_float() ? fmt::format("{}", value.get<double>()) : value.dump();
  }
  return text + "}";
}

}  // namespace navidrive::eval
