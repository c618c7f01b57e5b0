#include "navi/navigator.h"

#include <fmt/core.h>

#include "navi/sections.h"

namespace navidrive::navi {

void NaviRow::SetReply(const std::string& reply) {
  raw = reply;
  text = reply;
  const Sections s = ParseSections(reply);
  perception = s.perception;
  action = s.action;
  reasoning = s.reasoning;
  if (!s.complete()) {
    const std::string e = fmt::format("reply lacks section(s): {}", s.MissingNames());
    error = error.empty() ? e : error + "; " + e;
  }
}

}  // namespace navidrive::navi
