// What eval-l2 reads: the clips shard (ground truth, ego state, agents, cameras), prediction
// shards (K candidates per clip), and the optional commands / reasons shards, all joined by token.
// Bad prediction rows are never averaged in: each is excluded under one named reason and counted.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <unordered_map>
#include <vector>

#include "clip/plausibility.h"
#include "eval/collision.h"
#include "eval/metrics.h"
#include "util/status.h"

namespace navidrive::eval {

struct ClipTable {
  std::string path;
  int64_t num_rows = 0;
  std::vector<std::string> tokens;
  std::vector<std::string> scene_names;
  std::vector<double> gt_xy;     // n x 24
  std::vector<uint8_t> gt_ok;    // ground truth finite, within kMaxAbsCoordinateM
  std::vector<double> speed_mps;
  std::vector<double> accel_x_mps2;
  std::vector<double> yaw_rate_rps;
  std::vector<uint8_t> ego_ok;   // speed, accel, yaw rate finite
  bool has_agents = false;
  std::vector<int64_t> agent_offsets;  // n + 1, into agents
  std::vector<AgentBox> agents;
  bool has_cameras = false;
  std::vector<std::string> cam_front_path;  // empty when absent
  std::vector<double> cam_front_intrinsic;  // n x 9, row-major
  std::vector<double> cam_front_extrinsic;  // n x 7: sensor -> ego translation xyz, quaternion wxyz
  // With the optional keyframe_time_s column (nusc-slice writes it): the 12 future keyframes'
  // times, and the ground truth re-timed to the nominal 0.5 (i + 1) s (TruthAtNominalTimes);
  // nominal_ok is 0 where the times are unusable or the ground truth is not finite. Not for
  // keyframe-protocol clips (keyframe_valid), which hold 6 future keyframes.
  bool has_keyframe_times = false;
  std::vector<double> future_time_s;  // n x 12
  std::vector<double> nominal_gt_xy;  // n x 24
  std::vector<uint8_t> nominal_ok;
  // With the optional keyframe_valid column (nusc-slice --protocol keyframe): every figure ends at
  // horizon_waypoints (6: 3 s), and a clip that holds fewer future keyframes is not FutureOk:
  // every entry excludes it (short_future), as VAD and ST-P3 score only the samples with a full
  // 3 s. Without the column: 12, and every clip is FutureOk.
  bool keyframe_protocol = false;
  int horizon_waypoints = kNumFuture;
  std::vector<int8_t> future_held;  // per row: the future keyframes it holds (12 without the column)
  int64_t short_future = 0;         // rows that are not FutureOk
  std::unordered_map<std::string, int64_t> row_of_token;

  bool FutureOk(int64_t row) const { return future_held[row] >= horizon_waypoints; }
  const double* gt(int64_t row) const { return gt_xy.data() + row * kValuesPerCandidate; }
  const double* nominal_gt(int64_t row) const { return nominal_gt_xy.data() + row * kValuesPerCandidate; }
};

// Fails on an unreadable shard, a schema that is not the declared clips schema, duplicate tokens
// (a clips shard is keyed by token), or keyframe-protocol clips none of which holds 3 s of future.
// A clip whose ego state passes `plausible` is not ego_ok: the baselines exclude it, saying so.
Result<ClipTable> LoadClips(const std::string& path, const clip::PlausibilityBounds& plausible = {});

struct LoadPredictionOptions {
  int k = 0;  // use the first k candidates of each row; 0: all (the first scored row's count)
  // false (default): a row with any unusable candidate is excluded; true: unusable candidates are
  // dropped and the row is scored on the rest (its K then differs: counted in `rows_partial_k`).
  bool drop_invalid_candidates = false;
};

struct BadInputCounts {
  int64_t rows_total = 0;
  int64_t rows_scored = 0;
  // reason -> rows excluded for it (each row counted once, under its first reason, in this order):
  // duplicate_token, token_not_in_clips, null_row, no_candidates, fewer_than_k, wrong_waypoint_count,
  // non_finite, implausible_value (a coordinate beyond kMaxAbsCoordinateM), horizon_mismatch (6
  // waypoints where the shard's first scored row has 12, or the reverse), gt_non_finite,
  // short_future (a keyframe-protocol clip with less than 3 s of future)
  std::map<std::string, int64_t> excluded;
  int64_t candidates_dropped = 0;  // with drop_invalid_candidates
  int64_t rows_partial_k = 0;
  std::vector<std::string> examples;  // a few "token: reason (detail)" lines
  int64_t total_excluded() const;
};

struct PredictionSet {
  std::string name;
  std::string path;
  int k = 0;  // candidates per scored row (the K of min-of-K)
  // Waypoints per candidate: 12 (6 s), or 6 (3 s: a candidate of 12 values, or 24 whose last 12
  // are NaN). The first usable candidate sets it; a row of the other length is excluded. At most
  // the clips' horizon_waypoints (a 6 s prediction of keyframe-protocol clips is scored to 3 s).
  int num_waypoints = kNumFuture;
  std::vector<int64_t> clip_row;        // scored rows -> clips row
  std::vector<int32_t> num_candidates;  // per scored row (== k unless drop_invalid_candidates)
  std::vector<int64_t> offsets;         // per scored row, into xy (in candidates)
  std::vector<double> xy;               // candidates x 24
  // The rows excluded as short_future (keyframe protocol), kept for UniAD's masked at-time rule
  // (report_model.h): clips row, offset into xy and candidates of each.
  std::vector<int64_t> short_clip_row, short_offsets;
  std::vector<int32_t> short_num_candidates;
  BadInputCounts bad;
  const double* candidates(int64_t i) const { return xy.data() + offsets[i] * kValuesPerCandidate; }
};

// The waypoints column may be the declared list<fixed_size_list<float64, 24>> or any
// list<fixed_size_list<float32|float64, M>> / list<list<float32|float64>>: a candidate of 24
// values is 12 waypoints (or 6 when its last 12 are NaN), one of 12 values is 6 waypoints (a 3 s
// planner); any other count is a wrong waypoint count, not a schema error.
Result<PredictionSet> LoadPredictions(const std::string& path, const std::string& name, const ClipTable& clips,
                                      const LoadPredictionOptions& options);

// token -> value of a string column (commands: "command", reasons: "text"); nulls are skipped.
Result<std::unordered_map<std::string, std::string>> LoadTokenStrings(const std::string& path,
                                                                      const std::string& kind,
                                                                      const std::string& column);

}  // namespace navidrive::eval
