// The JSON Lines layout of the paper's released records (TAMU-CVRL/NaviDrive data/*.jsonl):
//   {"token": ["<sample token>"], "command": "<Keep_Straight>",
//    "wp_past": "(x, y, yaw), ... x4", "wp_future": "(x, y, yaw), ... x12",
//    "vel_val": 4.17, "acc_val": [0.18, -1.54], "yr_val": -0.27,
//    "action_past": "(a, k), ...", "action_future": "(a, k), ... x11",
//    "image_paths": [CAM_BACK, CAM_BACK_LEFT, CAM_FRONT_LEFT, CAM_FRONT, CAM_FRONT_RIGHT, CAM_BACK_RIGHT],
//    "reasons": ["Perception: ..."]}
// Numbers pass through float32 and are printed with 2 decimals ("%.2f", so "-0.00" happens), as
// the paper's loader did; vel/acc/yr are those values rounded to 2 decimals.
#pragma once

#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "clip/clips_layout.h"
#include "util/status.h"

namespace navidrive::release {

// "(x, y, yaw), (x, y, yaw), ..." from n triples.
std::string FormatWaypoints(const double* xyz, int n);
// A JSON number as Python's json.dumps writes round(float32(v), 2): "4.17", "-0.0", "3.0".
std::string FormatRounded(double v);

struct ExportRecord {
  std::string token;
  std::string command;  // without brackets
  const double* wp_past = nullptr;    // 12
  const double* wp_future = nullptr;  // 36
  double speed_mps = 0, accel_mps2[2] = {0, 0}, yaw_rate_rps = 0;
  std::vector<std::string> image_paths;  // 6 or none
  // Written only when present (an actions shard / a reasons shard was given).
  std::vector<std::array<double, 2>> action_future;  // "(a, k), ..." with 4 decimals
  std::optional<std::string> reason;                  // "reasons": [text]
};
std::string FormatRecordLine(const ExportRecord& r);  // one line, with '\n'

// export-navidrive: the shards of one run (clips, and optionally commands, reasons, actions; all
// row-aligned by token) -> the released record layout, so a run's Driver dataset drops into the
// original Python trainer. Without a commands shard the command comes from the endpoint rule.
struct ExportOptions {
  std::string clips_path, commands_path, reasons_path, actions_path;
  std::string out_path;
  Status Check() const;
};
Status ExportNavidrive(const ExportOptions& options);

// import-navidrive: the released layout (also the authors' full Qwen-32B / Gemini files) ->
// DIR/clips.arrow, commands.arrow, reasons.arrow, actions.arrow (same rows, same order).
struct ImportOptions {
  std::string jsonl_path;
  std::string out_dir;
  Status Check() const;
};

struct ImportStats {
  int64_t lines = 0;
  int64_t rows = 0;
  std::map<std::string, int64_t> unusable;  // reason -> count
};

// Rows that cannot be used (malformed JSON, missing or malformed required fields, unknown
// command, duplicate token) are left out of every shard and counted by reason; the import fails
// only when no row is usable or the file cannot be read.
Status ImportNavidrive(const ImportOptions& options, ImportStats* stats = nullptr);

// One parsed record (exposed for tests and other importers).
struct NavidriveRecord {
  std::string token;
  std::string command;  // without brackets
  std::array<double, clip::kPastWidth> wp_past{};
  std::array<double, clip::kFutureWidth> wp_future{};
  double vel_val = 0;
  std::array<double, 2> acc_val{};
  double yr_val = 0;
  std::vector<std::array<double, 2>> action_future;
  std::vector<std::string> image_paths;
  std::optional<std::string> reason;
};
// Parses one line; on failure *why_unusable names the reason class ("malformed JSON", ...) and
// the Status carries the detail.
Status ParseNavidriveLine(std::string_view line, NavidriveRecord* record, std::string* why_unusable);

}  // namespace navidrive::release
