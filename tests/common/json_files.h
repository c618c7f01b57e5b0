// Reading JSON and JSON Lines files in tests (tables, released records, reports).
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace navidrive::testing {

nlohmann::json ReadJson(const std::string& path);
std::vector<nlohmann::json> ReadJsonl(const std::string& path);  // blank lines skipped

}  // namespace navidrive::testing
