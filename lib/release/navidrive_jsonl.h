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
#include "clip/plausibility.h"
#include "command/labeler.h"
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
  std::vector<std::array<double, 2>> action_past;    // "(a, k), ..." with 4 decimals
  std::vector<std::array<double, 2>> action_future;  // likewise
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

// import-navidrive: the released layouts (the mini records, the authors' full Qwen-32B and
// Gemini files) -> DIR/clips.arrow, commands.arrow, reasons.arrow, actions.arrow (same rows, same
// order). Every layout the paper's repository released is read, row by row:
// - a record without "command" gets one derived from its waypoints (`command_source`: the
//   paper's endpoint rule, which leaks the future, or the leak-free past-heading rule);
// - waypoints may be (x, y, yaw) or (x, y) tuples; without yaw it is taken from the path (the
//   heading of each step, carried over steps under 5 cm) and the rows are counted;
// - numbers may have any count of decimals;
// - with `dataroot`, each record's scene is the one whose keyframe lies nearest its CAM_FRONT
//   time (within max_scene_gap_us), so that a scene-level split is possible.
// What was derived is logged and recorded in the shards' params.
struct ImportOptions {
  std::string jsonl_path;
  std::string out_dir;
  command::Source command_source = command::Source::kEndpoint;  // for records without a command
  std::string dataroot;                // optional: name each record's scene from these keyframes
  std::string version = "v1.0-trainval";  // the dataroot's table folder
  int64_t max_scene_gap_us = 50000;
  // A reasons field that is empty or not text: refused with its line (false), or the row kept
  // without reasoning and counted (true, --on-bad-reason skip).
  bool skip_bad_reason = false;
  // A line longer than this is no record (a file of another kind, a corrupt one): it is counted
  // unusable with its line number, not parsed. The file itself is read through a map, not a copy.
  int64_t max_line_bytes = 16ll << 20;
  // A record whose speed, acceleration or waypoint steps pass these is counted unusable.
  clip::PlausibilityBounds plausible;
  Status Check() const;
};

struct ImportStats {
  int64_t lines = 0;
  int64_t rows = 0;
  std::map<std::string, int64_t> unusable;  // reason -> count
  int64_t derived_commands = 0;  // rows whose command came from command_source
  int64_t yaw_from_path = 0;     // rows whose waypoints had no yaw
  int64_t bad_reasons = 0;       // rows kept without reasoning (skip_bad_reason)
  int64_t scenes = 0;            // distinct scene names (with a dataroot)
};

// Rows that cannot be used (malformed JSON, missing or malformed required fields, unknown
// command, duplicate token, no keyframe near its time) are left out of every shard and counted by
// reason, each logged with its line; the import fails only when no row is usable or the file
// cannot be read.
Status ImportNavidrive(const ImportOptions& options, ImportStats* stats = nullptr);

// One parsed record (exposed for tests and other importers).
struct NavidriveRecord {
  std::string token;
  std::string command;  // without brackets; empty when the record has none
  std::array<double, clip::kPastWidth> wp_past{};
  std::array<double, clip::kFutureWidth> wp_future{};
  bool yaw_from_path = false;  // the record's waypoints were (x, y) pairs
  double vel_val = 0;
  std::array<double, 2> acc_val{};
  double yr_val = 0;
  std::vector<std::array<double, 2>> action_past;  // the records' past controls; empty when absent
  std::vector<std::array<double, 2>> action_future;
  std::vector<std::string> image_paths;
  std::optional<std::string> reason;
  bool bad_reason = false;  // "reasons" present but empty or not text (the parse then fails unless skipping)
};
// Parses one line; on failure *why_unusable names the reason class ("malformed JSON", ...) and
// the Status carries the detail. `skip_bad_reason`: see ImportOptions.
Status ParseNavidriveLine(std::string_view line, NavidriveRecord* record, std::string* why_unusable,
                          bool skip_bad_reason = false);

// The relative yaw of each waypoint of an (x, y) path, filled into the third value of each
// (x, y, yaw) triple: past waypoints face the next one (the last, the ego origin), future ones
// the step from the one before (the first, from the origin); a step under 5 cm keeps its
// neighbour's heading (0 at the origin).
void YawFromPath(double* wp_past /* kNumPast x 3 */, double* wp_future /* kNumFuture x 3 */);

}  // namespace navidrive::release
