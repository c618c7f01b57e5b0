#include "navi/replay.h"

#include <nlohmann/json.hpp>

#include "util/file.h"

namespace navidrive::navi {

namespace {

// A record's sample token: a string or a 1-element list of strings; an empty result with *why set
// when it is neither.
std::string RecordToken(const nlohmann::json& j, std::string* why) {
  auto tok = j.find("token");
  if (tok == j.end()) {
    *why = "no \"token\" field";
    return "";
  }
  std::string token;
  if (tok->is_string()) {
    token = tok->get<std::string>();
  } else if (tok->is_array() && tok->size() == 1 && (*tok)[0].is_string()) {
    token = (*tok)[0].get<std::string>();
  } else {
    *why = "\"token\" is neither a string nor a 1-element list of strings";
    return "";
  }
  if (token.empty()) *why = "empty token";
  return token;
}

// The reasoning of a record: the first of "reasons", "reason", "reasoning", "text" present (the
// first element of a list); nullptr when none is.
const nlohmann::json* RecordText(const nlohmann::json& j) {
  for (const char* key : {"reasons", "reason", "reasoning", "text"}) {
    auto it = j.find(key);
    if (it == j.end()) continue;
    if (it->is_array() && !it->empty()) return &(*it)[0];
    return &*it;
  }
  return nullptr;
}

// Adds one non-blank line's record to t, or its problem to t->unusable.
void AddRecord(std::string_view line, ReplayTable* t) {
  auto bad = [&](const std::string& why) { t->unusable.push_back(fmt::format("line {}: {}", t->lines, why)); };
  const nlohmann::json j = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) return bad("malformed JSON");
  std::string why;
  const std::string token = RecordToken(j, &why);
  if (!why.empty()) return bad(why);
  const nlohmann::json* text = RecordText(j);
  if (!text) return bad(fmt::format("token {}: no \"reasons\" field", token));
  if (!text->is_string()) return bad(fmt::format("token {}: reasoning is not a string", token));
  if (!t->text_by_token.emplace(token, text->get<std::string>()).second) ++t->duplicates;
}

}  // namespace

Result<ReplayTable> LoadReplay(const std::string& path) {
  // Mapped, not copied: a file of gigabytes (a wrong --replay) costs no memory of its size.
  NAVI_ASSIGN_OR_RETURN(const auto file, MappedFile::Open(path));
  const std::string_view content = file->view();
  ReplayTable t;
  t.path = path;
  size_t pos = 0;
  while (pos < content.size()) {
    size_t eol = content.find('\n', pos);
    if (eol == std::string_view::npos) eol = content.size();
    const std::string_view line(content.data() + pos, eol - pos);
    pos = eol + 1;
    ++t.lines;
    if (line.find_first_not_of(" \t\r") == std::string_view::npos) {
      ++t.blank_lines;
      continue;
    }
    AddRecord(line, &t);
  }
  if (t.text_by_token.empty()) {
    return Status::InvalidData("{}: no usable record out of {} lines{}{}", path, t.lines,
                               t.unusable.empty() ? "" : "; first problem: ",
                               t.unusable.empty() ? "" : t.unusable.front());
  }
  return t;
}

}  // namespace navidrive::navi
