// eval-l2 import: another planner's predictions -> a predictions shard that eval-l2 scores against
// a clips shard. Rows are keyed by sample token (the clip's current keyframe), with one or K
// candidates of 6 (3 s) or 12 (6 s) waypoints at 2 Hz, waypoint i at t = 0.5 (i + 1) s.
//
// Inputs:
//   jsonl  one object per line: "token" (or "sample_token"), and the waypoints under
//          "waypoints", "trajectory" or "trajectories": [[x, y], ...] (one candidate) or
//          [[[x, y], ...], ...] (K candidates); points may carry more values (a yaw), only x and
//          y are read. Optional "scores": one number per candidate.
//   csv    a header naming token, step, x, y and optionally candidate and score; one row per
//          waypoint, step 1..N within a candidate, candidate 0..K-1 (0 when absent).
//   paper  the NaviDriveVLM code's inference JSONL, as eval-l2 import-paper reads it.
// Frames (--frame): ego (x forward, y left, the default and the clips' own), nuscenes (x right,
// y forward, as UniAD / VAD write plans), global (world coordinates, converted with the clip's
// ego_pose_world).
//
// With scores the candidates are written best first, so eval-l2's single-trajectory entry is the
// planner's own choice. A 3 s candidate is written as 12 waypoints whose last 6 are NaN (how
// eval-l2 recognises one). Errors name the file and line: an unknown layout, a waypoint count
// other than 6 or 12 (or unlike the earlier lines'), a candidate count unlike the earlier lines',
// a non-finite value, a duplicate token. Tokens that are not clips are counted and the first 5
// named; when no row is left the import fails. Nothing is written under --out on failure.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "util/status.h"

namespace navidrive::eval {

enum class PlannerFormat : uint8_t { kAuto, kJsonl, kCsv, kPaper };
enum class PlannerFrame : uint8_t { kEgo, kNuScenes, kGlobal };
Result<PlannerFormat> ParsePlannerFormat(std::string_view text);  // auto | jsonl | csv | paper
Result<PlannerFrame> ParsePlannerFrame(std::string_view text);    // ego | nuscenes | global

struct PlannerImportOptions {
  std::string input_path;
  std::string clips_path;  // required except for paper
  std::string out_path;
  PlannerFormat format = PlannerFormat::kAuto;  // auto: by extension (.csv: csv, else jsonl)
  PlannerFrame frame = PlannerFrame::kEgo;
  Status Check() const;
};

struct PlannerImportStats {
  int64_t rows_read = 0;
  int64_t rows_written = 0;
  int k = 0;
  int waypoints = 0;
  int64_t not_in_clips = 0;
  std::vector<std::string> not_in_clips_examples;  // the first 5
  int64_t moving = 0;            // written rows whose truth moves (first waypoint > 0.5 m away)
  int64_t moving_backwards = 0;  // ... whose first predicted waypoint is over 60 degrees off it
};

Status ImportPlanner(const PlannerImportOptions& options, PlannerImportStats* stats = nullptr);

}  // namespace navidrive::eval
