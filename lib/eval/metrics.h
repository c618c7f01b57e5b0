// Open-loop trajectory errors as published nuScenes planners report them, with the convention and
// the selection rule always named:
//  * "at_time" (UniAD, and the NaviDriveVLM code): the L2 error at the waypoint of time t
//    (2 Hz: index 1, 3, 5, 11 for 1, 2, 3, 6 s);
//  * "averaged" (ST-P3, VAD, AD-MLP): the mean of the errors of all waypoints up to t;
//  * ADE = mean error over the 12 waypoints, FDE = error at 6 s; failure = FDE > threshold (2 m);
//  * selection: min-of-K picks, per clip, the candidate with the lowest ADE (the paper's code) or
//    FDE against the ground truth (an oracle choice); "single" scores the first candidate.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "clip/clips_layout.h"
#include "util/status.h"

namespace navidrive::eval {

inline constexpr int kNumFuture = clip::kNumFuture;
inline constexpr int kValuesPerCandidate = 2 * kNumFuture;  // (x, y) per waypoint
inline constexpr double kStepS = 0.5;                      // waypoint i at t = 0.5 (i + 1) s
// A waypoint coordinate farther than this from the ego (1000 km) is no trajectory, and the squares
// of such errors overflow: the loaders exclude rows that hold one (implausible_value).
inline constexpr double kMaxAbsCoordinateM = 1e6;
inline constexpr int kNumHorizons = 4;
inline constexpr std::array<int, kNumHorizons> kHorizonIndex = {1, 3, 5, 11};
inline constexpr std::array<std::string_view, kNumHorizons> kHorizonKey = {"l2_1s", "l2_2s", "l2_3s", "l2_6s"};

enum class Selection : uint8_t { kMinAde, kMinFde, kSingle };
Result<Selection> ParseMinRule(std::string_view text);  // "ade" | "fde"
std::string_view MinRuleName(Selection s);               // "ade" | "fde" | "single"
// "min_ade_of_6", "min_fde_of_6", "single" (min-of-1 is single whatever the rule).
std::string SelectionLabel(Selection s, int k);

// A 3 s planner (UniAD, VAD, ST-P3) writes 6 waypoints: it is scored at 1 / 2 / 3 s in both
// conventions, and its 6 s error, ADE, FDE and failure are NaN (shown as "—" / null).
inline constexpr int kShortHorizonWaypoints = 6;

struct ClipScore {
  std::array<double, kNumFuture> l2_m{};  // NaN past num_waypoints
  double ade_m = 0;                       // NaN unless all 12 waypoints are predicted
  double fde_m = 0;                       // likewise
  int32_t selected = 0;  // candidate index that was scored
  int32_t num_waypoints = kNumFuture;
  // Of the scored trajectory (eval/comfort.h), set by the report's scoring: 1 / 0, NaN when unset.
  double comfortable = NAN;
  double progress = NAN;  // along the truth, a fraction of the truth's
};

// gt_xy: 24 values (x, y per waypoint); candidates: k x 24, of which the first num_waypoints
// (12, or 6 for a 3 s planner) are scored. Those values must be finite (the loaders exclude rows
// that are not). kSingle scores candidate 0; min-of-K by FDE picks by the error at the last
// predicted waypoint.
ClipScore ScoreClip(const double* gt_xy, const double* candidates, int k, Selection selection,
                    int num_waypoints = kNumFuture);

// Scores n clips whose candidates are stored back to back (k per clip) — the hot loop the
// benchmark measures.
void ScoreClips(const double* gt_xy, const double* candidates, int64_t n, int k, Selection selection,
                ClipScore* out);

// nuScenes keyframes, whose poses the waypoints are, come every 0.45-0.55 s, not every 0.5 s, so
// the truth "at 1 s" is where the car was at the second future keyframe, whenever that was.
// TruthAtNominalTimes re-times a ground truth (24 values) to the nominal 0.5 (i + 1) s from its
// 12 keyframes' times (s after the current keyframe): linear between the two keyframes around
// each nominal time (the current pose, (0, 0) at 0 s, first), and on at the last segment's
// velocity past the last keyframe. Returns false, `out_xy` untouched, unless the 12 times are
// finite and strictly increasing from above 0.
bool TruthAtNominalTimes(const double* gt_xy, const double* future_time_s, double* out_xy);

// The per-clip quantities every summary averages, in a fixed order.
enum Metric : int {
  kAtTime1s,
  kAtTime2s,
  kAtTime3s,
  kAtTime6s,
  kAtTimeAvg,  // mean of at-time 1, 2, 3 s (the paper's "Avg." column)
  kAveraged1s,
  kAveraged2s,
  kAveraged3s,
  kAveragedAvg,  // mean of averaged 1, 2, 3 s (ST-P3 / VAD "Avg.")
  kAde,
  kFde,
  kFailure,  // 1 when FDE > threshold
  kComfort,   // 1 when the scored trajectory is comfortable (eval/comfort.h)
  kProgress,  // its progress along the truth
  kNumMetrics,
};
// The report table that shows a metric as one of its columns.
enum class MetricTable : uint8_t { kAtTime, kAveraged, kLongHorizon, kComfort };

// Everything a writer needs to place a metric: a new metric is its Metric value, its line in
// PerClipMetrics and its row in GetMetricInfo; every writer (JSON, tables, driver-sft score) follows.
struct MetricInfo {
  std::string_view key;    // report.json: "at_time.l2_1s", ..., "ade", "fde", "failure_rate"
  std::string_view label;  // human label naming the convention
  // metrics.json (the DESIGN.md layout): the value sits at [json_group][json_name], or at
  // [json_name] when json_group is empty; an empty json_name leaves the metric out (the "avg"s).
  std::string_view json_group;
  std::string_view json_name;
  MetricTable table;
  // The column header in that table; {threshold_m} stands for the failure threshold.
  std::string_view column;
  bool is_rate = false;      // a fraction of clips: shown as a percentage
  bool ci_in_table = false;  // the table also shows this metric's 95 % CI
};
const MetricInfo& GetMetricInfo(int metric);

using MetricRow = std::array<double, kNumMetrics>;
MetricRow PerClipMetrics(const ClipScore& s, double failure_threshold_m);

struct Summary {
  int64_t n = 0;
  MetricRow mean{};  // zeros when n == 0: check n before using (writers emit null)
};
// Mean of each metric over `rows` (or over rows[subset[i]] when subset is given).
Summary Summarize(const std::vector<MetricRow>& rows, const std::vector<int64_t>* subset = nullptr);

}  // namespace navidrive::eval
