// import-paper: the NaviDriveVLM code's inference output (results/inference/<name>.jsonl, one JSON
// object per line: "token" (a string or a one-element list), "gt_waypoints" [N][2],
// "pred_waypoints" [6][N][2] — or the older single "predicted_output" [N][2]) -> a predictions
// shard, and, when the lines carry the ground truth, a clips shard holding it so the same code
// scores them.
//
// A candidate that is not 12 (x, y) pairs of numbers (the paper's parser can return fewer points,
// or none) is written as 12 NaN pairs in its slot, so K and the candidates' order are kept and
// eval-l2 excludes the row explicitly (non_finite); the import counts them. The clips shard holds
// what the paper layout has: wp_future (x, y; the yaw is the heading of each segment, since the
// layout has no yaw), and NaN for the ego state and the past (ego_state_source =
// "paper_layout_unknown"), so the built-in baselines exclude those rows rather than invent a state.
#pragma once

#include <cstdint>
#include <map>
#include <string>

#include "util/status.h"

namespace navidrive::eval {

struct PaperImportOptions {
  std::string input_path;      // the JSONL
  std::string out_path;        // predictions shard
  std::string clips_out_path;  // optional: clips shard from gt_waypoints
  std::string scene_name = "unknown";
  Status Check() const;
};

struct PaperImportStats {
  int64_t lines = 0;
  int64_t rows = 0;
  int64_t rows_with_gt = 0;
  int64_t candidates = 0;
  int64_t candidates_unusable = 0;  // written as NaN
  std::map<std::string, int64_t> lines_skipped;  // reason -> count
};

Status ImportPaperLayout(const PaperImportOptions& options, PaperImportStats* stats = nullptr);

}  // namespace navidrive::eval
