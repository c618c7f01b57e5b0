// import-navidrive: a released JSONL file -> the four shards of one run.
#include <algorithm>
#include <charconv>
#include <set>
#include <unordered_set>

#include <fmt/core.h>

#include "clip/clips_shard.h"
#include "command/command.h"
#include "release/navidrive_jsonl.h"
#include "release/scene_finder.h"
#include "shard/declared.h"
#include "shard/writer.h"
#include "util/file.h"
#include "util/hash.h"
#include "util/json.h"
#include "util/logging.h"
#include "util/progress.h"

namespace navidrive::release {

using namespace navidrive::clip;

namespace {

// The CAM_FRONT file name ends in its capture time ("..__CAM_FRONT__1538984235412460.jpg"): the
// best timestamp a record carries (within ~50 ms of the LIDAR_TOP keyframe time).
int64_t TimestampFromImagePaths(const std::vector<std::string>& paths) {
  for (const std::string& p : paths) {
    if (p.find("CAM_FRONT__") == std::string::npos) continue;
    const size_t end = p.rfind('.');
    const size_t begin = p.rfind("__");
    if (end == std::string::npos || begin == std::string::npos || begin + 2 >= end) continue;
    int64_t t = 0;
    auto [ptr, ec] = std::from_chars(p.data() + begin + 2, p.data() + end, t);
    if (ec == std::errc() && ptr == p.data() + end) return t;
  }
  return 0;
}

// A usable record and the scene it belongs to ("" without a dataroot).
struct ImportRow {
  NavidriveRecord rec;
  std::string scene;
};

// What a record lacks, filled in: the scene from the dataroot, the command by the chosen rule.
// Counted in `stats` only once the row is usable.
Status Complete(const ImportOptions& o, const SceneFinder* scenes, ImportRow* row, std::string* why,
                ImportStats* stats) {
  NavidriveRecord& r = row->rec;
  if (scenes) {
    Result<std::string> scene = scenes->SceneOf(r.token, TimestampFromImagePaths(r.image_paths));
    if (!scene.ok()) {
      *why = "no scene in the dataroot";
      return scene.status();
    }
    row->scene = *std::move(scene);
  }
  if (r.command.empty()) {
    const command::Thresholds rule;  // the released records' 2-decimal rounding
    const command::Command c = o.command_source == command::Source::kPastHeading
                                   ? command::ClassifyPastHeading(r.wp_past.data(), rule)
                                   : command::ClassifyEndpoint(r.wp_future[kEndpointX], r.wp_future[kEndpointY], rule);
    r.command = std::string(command::CommandName(c));
    ++stats->derived_commands;
  }
  if (r.yaw_from_path) ++stats->yaw_from_path;
  if (r.bad_reason) ++stats->bad_reasons;
  return Status::Ok();
}

// The JSON values of one line, whitespace between them dropped: "{...} {...}" is two (a file
// joined without newlines), and text that is not a value becomes a piece of its own, which the
// parser then refuses with the line.
std::vector<std::string_view> SplitJsonValues(std::string_view line) {
  std::vector<std::string_view> values;
  size_t start = std::string_view::npos;
  int depth = 0;
  bool in_string = false, escaped = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (start == std::string_view::npos) {
      if (c == ' ' || c == '\t' || c == '\r') continue;
      start = i;
    }
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') in_string = true;
    if (c == '{' || c == '[') ++depth;
    if ((c == '}' || c == ']') && --depth == 0) {
      values.push_back(line.substr(start, i + 1 - start));
      start = std::string_view::npos;
    }
  }
  if (start != std::string_view::npos) values.push_back(line.substr(start));
  return values;
}

// The lines of `text`, ended by LF, CRLF or a lone CR (JSON text holds none of them raw), after a
// UTF-8 byte-order mark, which is skipped.
std::vector<std::string_view> SplitLines(std::string_view text) {
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  std::vector<std::string_view> lines;
  size_t pos = 0;
  while (pos < text.size()) {
    const size_t end = std::min(text.find_first_of("\r\n", pos), text.size());
    lines.push_back(text.substr(pos, end - pos));
    pos = end + (text.substr(end, 2) == "\r\n" ? 2 : 1);
  }
  return lines;
}

// One record of line `line_no`: a usable row appended to `rows`, else counted and logged.
void ReadRecord(const ImportOptions& o, std::string_view value, int64_t line_no, const SceneFinder* scenes,
                std::unordered_set<std::string>* seen, std::vector<ImportRow>* rows, ImportStats* stats,
                int64_t* unusable) {
  constexpr int64_t kLoggedRows = 20;
  ++stats->lines;
  ImportRow row;
  std::string why;
  Status st = ParseNavidriveLine(value, &row.rec, &why, o.skip_bad_reason);
  if (st.ok()) {
    const NavidriveRecord& r = row.rec;
    std::string implausible = ImplausibleEgoState(r.vel_val, r.acc_val[0], r.acc_val[1], o.plausible);
    if (implausible.empty()) implausible = ImplausibleStep(r.wp_past.data(), r.wp_future.data(), o.plausible);
    if (!implausible.empty()) {
      why = "implausible values";
      st = Status::InvalidData("token {}: {}", r.token, implausible);
    }
  }
  if (st.ok() && !seen->insert(row.rec.token).second) {
    why = "duplicate token";
    st = Status::InvalidData("token {} appeared before", row.rec.token);
  }
  if (st.ok()) st = Complete(o, scenes, &row, &why, stats);
  if (!st.ok()) {
    ++stats->unusable[why];
    if ((*unusable)++ < kLoggedRows) log::Warn("{}:{}: unusable row ({}): {}", o.jsonl_path, line_no, why, st.message());
    return;
  }
  rows->push_back(std::move(row));
}

// The usable records of the file, in order; each unusable one logged with its line (the first 20)
// and counted in `stats` by reason. A line holding several records has each read, and is named.
Result<std::vector<ImportRow>> ReadRecords(const ImportOptions& o, std::string_view text, const SceneFinder* scenes,
                                           ImportStats* stats) {
  constexpr int64_t kLoggedRows = 20;
  std::vector<ImportRow> rows;
  std::unordered_set<std::string> seen;
  int64_t line_no = 0, unusable = 0, joined_lines = 0;
  for (std::string_view line : SplitLines(text)) {
    ++line_no;
    if (static_cast<int64_t>(line.size()) > o.max_line_bytes) {
      ++stats->lines;
      ++stats->unusable["line over --max-line-bytes"];
      if (unusable++ < kLoggedRows) {
        log::Warn("{}:{}: unusable row: the line is {} bytes, over --max-line-bytes {}", o.jsonl_path, line_no,
                  line.size(), o.max_line_bytes);
      }
      continue;
    }
    const std::vector<std::string_view> values = SplitJsonValues(line);
    if (values.size() > 1 && joined_lines++ < kLoggedRows) {
      log::Warn("{}:{}: {} JSON values on one line (the layout is one record a line): each is read as a record",
                o.jsonl_path, line_no, values.size());
    }
    for (std::string_view value : values) ReadRecord(o, value, line_no, scenes, &seen, &rows, stats, &unusable);
  }
  if (unusable > kLoggedRows) log::Warn("{}: {} more unusable rows not listed", o.jsonl_path, unusable - kLoggedRows);
  stats->rows = static_cast<int64_t>(rows.size());
  return rows;
}

// The shards' params: the source, and what the import derived (nothing for a file that lacks
// nothing, so such an import's shards are as before).
std::string ImportParams(const ImportOptions& o, const ImportStats& stats) {
  Json params = {{"source", "navidrive-jsonl"}};
  if (stats.derived_commands > 0) {
    params["command_source"] = command::SourceName(o.command_source);
    params["derived_commands"] = stats.derived_commands;
  }
  if (stats.yaw_from_path > 0) params["yaw_from_path"] = stats.yaw_from_path;
  if (stats.bad_reasons > 0) params["rows_without_reasoning"] = stats.bad_reasons;
  if (!o.dataroot.empty()) {
    params["scenes_from"] = "dataroot keyframes";
    params["version"] = o.version;
    params["max_scene_gap_us"] = o.max_scene_gap_us;
  }
  return DumpSpaced(params);
}

// "reason: n, ..." of the unusable rows, and their total.
std::string UnusableSummary(const ImportStats& stats, int64_t* total) {
  *total = 0;
  std::string reasons;
  for (const auto& [why, n] : stats.unusable) {
    *total += n;
    reasons += fmt::format("{}{}: {}", reasons.empty() ? "" : ", ", why, n);
  }
  return reasons;
}

// The four shards import-navidrive writes, all with the same provenance.
struct ImportWriters {
  std::unique_ptr<ClipsWriter> clips;
  std::unique_ptr<shard::ShardWriter> commands, reasons, actions;

  Status Open(const std::string& out_dir, const std::string& params, const std::string& input_hash);
  Status Append(const ImportRow& row);
  Status Finish();
};

Status ImportWriters::Open(const std::string& out_dir, const std::string& params, const std::string& input_hash) {
  auto stamp = [&](shard::ShardMetadata* meta) {
    meta->params_json = params;
    meta->input_hashes = {{"navidrive_jsonl", input_hash}};
  };
  // The actions shard also carries the records' action_past, as action-fit's actions_past column.
  auto open = [&](const char* kind, bool with_past = false) -> Result<std::unique_ptr<shard::ShardWriter>> {
    NAVI_ASSIGN_OR_RETURN(const shard::DeclaredSchema* d, shard::FindDeclaredSchema(kind));
    shard::Schema schema = d->ToSchema();
    if (with_past) {
      schema.fields.push_back({"actions_past", schema.fields[schema.FieldIndex("actions_future")].type, false,
                               {{"unit", "m/s^2, 1/m"}}});
    }
    shard::ShardMetadata meta = d->BaseMetadata("nusc-slice");
    stamp(&meta);
    meta.StampOnto(&schema);
    return shard::ShardWriter::Open(out_dir + "/" + kind + ".arrow", std::move(schema));
  };
  ClipsWriterOptions options;
  options.columns = {ClipsColumn::kImagePaths};
  options.image_paths_layout = ImagePathsLayout::kAsListed;
  NAVI_ASSIGN_OR_RETURN(shard::ShardMetadata meta, ClipsWriter::Metadata("nusc-slice"));
  stamp(&meta);
  NAVI_ASSIGN_OR_RETURN(clips, ClipsWriter::Open(out_dir + "/clips.arrow", options, std::move(meta)));
  NAVI_ASSIGN_OR_RETURN(commands, open("commands"));
  NAVI_ASSIGN_OR_RETURN(reasons, open("reasons"));
  NAVI_ASSIGN_OR_RETURN(actions, open("actions", /*with_past=*/true));
  return Status::Ok();
}

Status ImportWriters::Append(const ImportRow& import_row) {
  const NavidriveRecord& r = import_row.rec;
  const std::vector<std::optional<std::string_view>> paths(r.image_paths.begin(), r.image_paths.end());
  ClipsRow row;
  row.token = r.token;
  row.scene_name = import_row.scene;  // "" without a dataroot: the records carry no scene name
  row.timestamp_us = TimestampFromImagePaths(r.image_paths);
  row.wp_past = r.wp_past.data();
  row.wp_future = r.wp_future.data();
  row.speed_mps = r.vel_val;
  row.accel_mps2 = r.acc_val.data();
  row.yaw_rate_rps = r.yr_val;
  row.ego_state_source = "can_bus";
  row.image_paths = paths;
  NAVI_RETURN_IF_ERROR(clips->Append(row));

  NAVI_RETURN_IF_ERROR(commands->column<shard::StringBuilder>("token").Append(r.token));
  NAVI_RETURN_IF_ERROR(commands->column<shard::StringBuilder>("command").Append(r.command));
  NAVI_RETURN_IF_ERROR(commands->EndRows(1));

  NAVI_RETURN_IF_ERROR(reasons->column<shard::StringBuilder>("token").Append(r.token));
  if (r.reason) {
    NAVI_RETURN_IF_ERROR(reasons->column<shard::StringBuilder>("text").Append(*r.reason));
  } else {
    reasons->column<shard::StringBuilder>("text").AppendNull();
  }
  NAVI_RETURN_IF_ERROR(reasons->EndRows(1));

  NAVI_RETURN_IF_ERROR(actions->column<shard::StringBuilder>("token").Append(r.token));
  auto& act = actions->column<shard::ListBuilder>("actions_future");
  act.Append();
  for (const auto& a : r.action_future) act.child_as<shard::FixedSizeListBuilder>().AppendValues(a.data());
  auto& past = actions->column<shard::ListBuilder>("actions_past");
  past.Append();
  for (const auto& a : r.action_past) past.child_as<shard::FixedSizeListBuilder>().AppendValues(a.data());
  return actions->EndRows(1);
}

Status ImportWriters::Finish() {
  NAVI_RETURN_IF_ERROR(clips->Finish());
  NAVI_RETURN_IF_ERROR(commands->Finish());
  NAVI_RETURN_IF_ERROR(reasons->Finish());
  return actions->Finish();
}

// What the import derived, said once: commands, yaw, skipped reasoning, scenes.
void LogDerived(const ImportOptions& o, const ImportStats& stats) {
  if (stats.derived_commands > 0) {
    log::Info("{} of {} records have no command: derived by the {} rule ({})", stats.derived_commands, stats.rows,
              command::SourceName(o.command_source),
              o.command_source == command::Source::kEndpoint ? "the paper's, from the 6 s endpoint: it leaks the future"
                                                             : "from the past trajectory: no leak");
  }
  if (stats.yaw_from_path > 0) {
    log::Info("{} records give (x, y) waypoints: yaw taken from the path (the heading of each step)",
              stats.yaw_from_path);
  }
  if (stats.bad_reasons > 0) log::Warn("{} records kept without reasoning (--on-bad-reason skip)", stats.bad_reasons);
  if (!o.dataroot.empty()) log::Info("{} scenes named from {}'s keyframes", stats.scenes, o.dataroot);
}

}  // namespace

Status ImportOptions::Check() const {
  if (jsonl_path.empty()) return Status::InvalidArgument("import-navidrive: give the JSONL file");
  if (out_dir.empty()) return Status::InvalidArgument("import-navidrive: --out DIR is required");
  if (max_scene_gap_us <= 0) return Status::InvalidArgument("--max-scene-gap-ms must be > 0");
  if (max_line_bytes < 1) return Status::InvalidArgument("--max-line-bytes must be >= 1");
  NAVI_RETURN_IF_ERROR(plausible.Check());
  return Status::Ok();
}

Status ImportNavidrive(const ImportOptions& o, ImportStats* stats_out) {
  NAVI_RETURN_IF_ERROR(o.Check());
  NAVI_ASSIGN_OR_RETURN(const auto file, MappedFile::Open(o.jsonl_path));
  NAVI_ASSIGN_OR_RETURN(std::string input_hash, HashFile(o.jsonl_path));
  std::unique_ptr<SceneFinder> scenes;
  if (!o.dataroot.empty()) {
    NAVI_ASSIGN_OR_RETURN(scenes, SceneFinder::Open(o.dataroot, o.version, o.max_scene_gap_us));
  }
  ImportStats stats;
  NAVI_ASSIGN_OR_RETURN(const std::vector<ImportRow> rows, ReadRecords(o, file->view(), scenes.get(), &stats));
  int64_t unusable = 0;
  const std::string reasons = UnusableSummary(stats, &unusable);
  if (rows.empty()) {
    return Status::InvalidData("{}: no usable rows out of {} ({})", o.jsonl_path, stats.lines,
                               reasons.empty() ? "empty file" : reasons);
  }
  if (scenes) {
    std::set<std::string> scene_names;
    for (const ImportRow& r : rows) scene_names.insert(r.scene);
    stats.scenes = static_cast<int64_t>(scene_names.size());
  }

  // The four shards appear together or not at all: a failed or killed run leaves none of them.
  NAVI_ASSIGN_OR_RETURN(auto outputs, AtomicFileSet::Create(o.out_dir));
  ImportWriters writers;
  NAVI_RETURN_IF_ERROR(writers.Open(outputs->path(), ImportParams(o, stats), input_hash));
  Progress progress("importing records", stats.rows, "records");
  for (const ImportRow& r : rows) {
    NAVI_RETURN_IF_ERROR(writers.Append(r));
    progress.Add(1);
  }
  NAVI_RETURN_IF_ERROR(writers.Finish());
  NAVI_RETURN_IF_ERROR(outputs->Commit());
  progress.Finish();
  LogDerived(o, stats);
  log::Info("imported {} of {} records from {} into {}/{{clips,commands,reasons,actions}}.arrow; {} unusable{}{}{}",
            stats.rows, stats.lines, o.jsonl_path, o.out_dir, unusable, unusable ? " (" : "", reasons,
            unusable ? ")" : "");
  if (stats_out) *stats_out = stats;
  return Status::Ok();
}

}  // namespace navidrive::release
