#include "navi/action_cues.h"

#include <cctype>
#include <string>
#include <vector>

#include <fmt/core.h>

namespace navidrive::navi {
namespace {

struct Cue {
  std::string text;
  Intent intent;
  bool stem;  // matches a word prefix ("decelerat" in "decelerate")
};

std::vector<Cue> MakeCues() {
  std::vector<Cue> cues;
  const char* verbs[] = {"turn",  "turning", "bear",  "bearing", "veer",  "veering", "steer", "steering",
                         "merge", "merging", "shift", "shifting", "move", "moving",  "curve", "curving",
                         "head",  "heading", "go",    "make a",  "keep",  "swerve",  "nudge"};
  const char* mods[] = {" ", " slightly ", " to the ", " gently ", " slightly to the ", " sharply "};
  for (const char* side : {"left", "right"}) {
    const Intent in = side[0] == 'l' ? Intent::kLeft : Intent::kRight;
    for (const char* v : verbs) {
      for (const char* m : mods) cues.push_back({fmt::format("{}{}{}", v, m, side), in, false});
    }
    for (const char* pattern : {"{} turn", "{}-hand turn", "{} hand turn", "slight {}", "hard {}", "into the {} lane",
                                "change lanes to the {}", "lane change to the {}", "{} lane change",
                                "change to the {} lane"}) {
      cues.push_back({fmt::format(fmt::runtime(pattern), side), in, false});
    }
  }
  for (const char* s : {"stop", "slow", "decelerat", "brak", "yield", "halt", "wait", "reduce speed", "reducing speed",
                        "reduce your speed", "remain stationary", "remain stopped", "hold position", "give way",
                        "ease off"}) {
    cues.push_back({s, Intent::kStopSlow, true});
  }
  for (const char* s : {"straight", "maintain", "continu", "proceed", "follow", "keep going", "keep driving",
                        "keep moving", "accelerat", "speed up", "cruise", "drive forward", "move forward",
                        "stay in", "pull away", "keep in lane", "keep the lane", "keep to the lane", "keep a steady", "keep a constant",
                        "keep its lane", "keep your lane", "keep the current", "keep pace", "go ahead"}) {
    cues.push_back({s, Intent::kKeep, true});
  }
  return cues;
}

bool IsWordChar(char c) { return std::isalnum(static_cast<unsigned char>(c)) != 0; }

// Where `cue` first occurs in `s` (lower case) as whole words (a stem may end mid-word); npos if not.
size_t FindCue(const std::string& s, const Cue& cue) {
  size_t pos = 0;
  while ((pos = s.find(cue.text, pos)) != std::string::npos) {
    const bool start_ok = pos == 0 || !IsWordChar(s[pos - 1]);
    const size_t end = pos + cue.text.size();
    const bool end_ok = cue.stem || end == s.size() || !IsWordChar(s[end]);
    if (start_ok && end_ok) return pos;
    ++pos;
  }
  return std::string::npos;
}

const std::vector<Cue>& Cues() {
  static const std::vector<Cue> cues = MakeCues();
  return cues;
}

std::string Lower(std::string_view text) {
  std::string s(text);
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

Intent ClassifyAction(std::string_view action) {
  const std::string s = Lower(action);
  size_t best = std::string::npos, best_len = 0;
  Intent intent = Intent::kUnknown;
  for (const Cue& cue : Cues()) {
    const size_t pos = FindCue(s, cue);
    if (pos != std::string::npos && (pos < best || (pos == best && cue.text.size() > best_len))) {
      best = pos;
      best_len = cue.text.size();
      intent = cue.intent;
    }
  }
  return intent;
}

ActionCues FindCues(std::string_view action) {
  const std::string s = Lower(action);
  ActionCues found;
  for (const Cue& cue : Cues()) {
    if (FindCue(s, cue) == std::string::npos) continue;
    switch (cue.intent) {
      case Intent::kStopSlow: found.slow = true; break;
      case Intent::kKeep: found.keep = true; break;
      case Intent::kLeft: found.left = true; break;
      case Intent::kRight: found.right = true; break;
      case Intent::kUnknown: break;
    }
  }
  return found;
}

Lateral LateralOf(const ActionCues& c) {
  if (c.left && c.right) return Lateral::kBoth;
  if (c.left) return Lateral::kLeft;
  if (c.right) return Lateral::kRight;
  return Lateral::kStraight;
}

}  // namespace navidrive::navi
