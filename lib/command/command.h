// The six high-level commands of NaviDriveVLM and the rules that derive them.
//
// The paper labels a clip from the last future waypoint (x, y) at 6 s, read back from its
// 2-decimal text: x <= 5 m -> Decelerate_Stop; else y > 5 -> Hard_Left, 2 < y <= 5 -> Slight_Left,
// |y| <= 2 -> Keep_Straight, -5 <= y < -2 -> Slight_Right, y < -5 -> Hard_Right. That command is a
// function of the ground truth the Driver is scored on, so it leaks the answer into the input.
// ClassifyPastHeading() is the non-leaking alternative: it extrapolates the last second of the
// past trajectory (constant speed and yaw rate) to 6 s and applies the same rule.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "util/status.h"

namespace navidrive::command {

enum class Command : uint8_t { kHardLeft, kSlightLeft, kKeepStraight, kSlightRight, kHardRight, kDecelerateStop };
inline constexpr int kNumCommands = 6;
inline constexpr std::array<std::string_view, kNumCommands> kCommandNames = {
    "Hard_Left", "Slight_Left", "Keep_Straight", "Slight_Right", "Hard_Right", "Decelerate_Stop"};

inline std::string_view CommandName(Command c) { return kCommandNames[static_cast<int>(c)]; }
// Accepts "Keep_Straight" and the released records' "<Keep_Straight>".
Result<Command> ParseCommand(std::string_view text);

struct Thresholds {
  double stop_x_m = 5.0;    // x <= this: Decelerate_Stop
  double slight_y_m = 2.0;  // |y| <= this: Keep_Straight
  double hard_y_m = 5.0;    // |y| > this: Hard_Left / Hard_Right
  // Round x and y as the released records do before classifying (their float32 value printed
  // with this many decimals, then read back); -1 classifies the exact values.
  int round_decimals = 2;
  Status Check() const;
};

// The value as the released records carry it: float32, printed with `decimals` decimals.
double RoundLikeRecords(double value, int decimals);

Command ClassifyEndpoint(double x_m, double y_m, const Thresholds& t);

// From wp_past only (4 x (x, y, yaw), oldest first, t = -2.0 ... -0.5 s, current ego frame).
Command ClassifyPastHeading(const double* wp_past, const Thresholds& t, double horizon_s = 6.0);

}  // namespace navidrive::command
