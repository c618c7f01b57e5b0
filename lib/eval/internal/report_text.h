// The wording and number formats the eval-l2 writers share, defined once so that report.json,
// report.md and index.html say the same thing.
#pragma once

#include <cmath>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "eval/metrics.h"

namespace navidrive::eval {

inline constexpr const char* kProtocol =
    "Open-loop L2 in the current ego frame (x forward, y left), waypoints at t = 0.5 (i + 1) s. "
    "at_time (UniAD, the NaviDriveVLM code): error at the waypoint of t (indices 1, 3, 5, 11). "
    "averaged (ST-P3, VAD, AD-MLP): mean error over the waypoints up to t. "
    "min_ade_of_K / min_fde_of_K: per clip, the candidate with the lowest ADE / FDE against the ground truth "
    "(an oracle choice); single: the first candidate (or a baseline's one trajectory). "
    "failure_rate: fraction of clips with L2 at 6 s above the threshold.";

inline constexpr const char* kNominalTimeProtocol =
    "Diagnostic, beside the headline figures: the same selection rule and errors, with the ground truth re-timed "
    "from its keyframes' times (keyframe_time_s) to the nominal 0.5 (i + 1) s - linear between the keyframes "
    "around each time, the last segment's velocity past the last one. nuScenes keyframes come every 0.45-0.55 s, "
    "so the keyframe truth 'at 1 s' is where the car was at the second future keyframe; the difference between "
    "the two is the part of the error that is keyframe timing, which the past keyframes' times do not foretell.";

inline constexpr const char* kCollisionProtocol =
    "Ego box 1.85 m x 4.084 m centred on each future waypoint, oriented along the segment from the previous "
    "waypoint (origin before the first; a segment under 5 cm keeps the previous heading); agent boxes of the "
    "same future keyframe from the clips' agents column; oriented-box overlap by the separating axis theorem. "
    "Steps where the ground-truth trajectory itself collides are masked out (numerator and denominator). "
    "at_time: rate at the step of t; averaged: mean of the per-step rates up to t.";

inline constexpr const char* kComfortProtocol =
    "NAVSIM's comfort terms from the trajectory alone: the ego at the origin at 0 s and the waypoints every "
    "0.5 s, differentiated by a Savitzky-Golay filter (window 5, order 2); comfortable when at every point the "
    "longitudinal acceleration is in (-4.05, 2.40) m/s^2, |lateral acceleration| < 4.89 m/s^2, |jerk| < "
    "8.37 m/s^3, |longitudinal jerk| < 4.13 m/s^3, |yaw rate| < 0.95 rad/s and |yaw acceleration| < 1.93 "
    "rad/s^2. Progress: the arc length along the ground-truth path at the point nearest the plan's last "
    "waypoint, over the truth's length to the same time (at most 1; 1 where the truth moves under 1 m). The "
    "worst columns are each term's extreme over the entry's clips: the lowest and highest longitudinal "
    "acceleration, the largest absolute value of the others.";

// How a paired table names a metric it compares: in its column header ("Δ at-time Avg. L2 (m)")
// and as report.json's label of the comparison.
struct PairedMetricText {
  std::string_view column;
  std::string_view json_label;
};
inline PairedMetricText PairedText(Metric m) {
  switch (m) {
    case kAtTimeAvg:
      return {"at-time Avg. L2", "mean of at-time L2 at 1/2/3 s (m), paired bootstrap on common tokens"};
    case kAveragedAvg:
      return {"averaged Avg. L2", "mean of averaged L2 at 1/2/3 s (m), paired bootstrap on common tokens"};
    case kAde: return {"ADE", "ADE (m), paired bootstrap on common tokens"};
    default: return {GetMetricInfo(m).key, GetMetricInfo(m).label};
  }
}

// v rounded to `decimals` places, as the JSON files store it.
inline double Rounded(double v, int decimals = 6) {
  const double s = std::pow(10.0, decimals);
  return std::round(v * s) / s;
}

// A JSON number rounded to `decimals` places; null when not finite.
inline nlohmann::ordered_json Num(double v, int decimals = 6) {
  if (!std::isfinite(v)) return nullptr;
  return Rounded(v, decimals);
}

// A table number: `decimals` places, "—" when not finite.
std::string Fmt(double v, int decimals = 3);

// The first 8 characters of a token, for file names and titles.
std::string ShortToken(const std::string& token);

std::string HtmlEscape(std::string_view text);

}  // namespace navidrive::eval
