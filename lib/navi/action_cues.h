// The Navigator's Action section read as driving intents, by keyword cues ("slow down", "turn
// left", "keep straight", ... about 300 phrasings, word-bounded, case-blind).
#pragma once

#include <array>
#include <string_view>

namespace navidrive::navi {

enum class Intent { kStopSlow = 0, kKeep, kLeft, kRight, kUnknown };
inline constexpr int kNumIntents = 5;  // the 4 classes + unknown (no cue, no Action section)
inline constexpr std::array<std::string_view, kNumIntents> kIntentNames = {"stop/slow", "keep", "left", "right",
                                                                            "unknown"};

// One class for the whole sentence: the earliest cue wins ("Slow down, then turn left" is
// stop/slow).
Intent ClassifyAction(std::string_view action_text);

// Every cue of the sentence, by axis: "slow down and steer right" is slow and right.
struct ActionCues {
  bool slow = false;  // a stop / slow / brake / yield cue
  bool keep = false;  // a keep / maintain / proceed / accelerate cue
  bool left = false, right = false;
};
ActionCues FindCues(std::string_view action_text);

// The lateral intent of the cues: a side, straight (no side named), or both sides named.
enum class Lateral { kLeft = 0, kStraight, kRight, kBoth };
inline constexpr int kNumLateral = 4;
inline constexpr std::array<std::string_view, kNumLateral> kLateralNames = {"left", "straight", "right",
                                                                            "left+right"};
Lateral LateralOf(const ActionCues& cues);

}  // namespace navidrive::navi
