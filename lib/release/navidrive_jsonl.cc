#include "release/navidrive_jsonl.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <unordered_set>

#include <fmt/core.h>
#include <simdjson.h>

#include "clip/clips_shard.h"
#include "clip/row_shards.h"
#include "command/command.h"
#include "shard/declared.h"
#include "shard/reader.h"
#include "shard/writer.h"
#include "util/cli.h"
#include "util/file.h"
#include "util/hash.h"
#include "util/json.h"
#include "util/logging.h"
#include "util/progress.h"

namespace navidrive::release {

using namespace navidrive::clip;
namespace {

std::string Fixed2(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.2f", static_cast<double>(static_cast<float>(v)));
  return buf;
}

// Parses "(a, b, c), (d, e, f)" into exactly `n` tuples of `arity` numbers.
bool ParseTuples(std::string_view s, int arity, double* out, int* count, int max_tuples) {
  int tuples = 0;
  size_t i = 0;
  auto skip_ws = [&] {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t' || s[i] == '\n')) ++i;
  };
  skip_ws();
  while (i < s.size()) {
    if (s[i] != '(') return false;
    ++i;
    if (tuples >= max_tuples) return false;
    for (int k = 0; k < arity; ++k) {
      skip_ws();
      const char* begin = s.data() + i;
      double v;
      auto [p, ec] = std::from_chars(begin, s.data() + s.size(), v);
      if (ec != std::errc()) return false;
      out[tuples * arity + k] = v;
      i = p - s.data();
      skip_ws();
      if (k + 1 < arity) {
        if (i >= s.size() || s[i] != ',') return false;
        ++i;
      }
    }
    if (i >= s.size() || s[i] != ')') return false;
    ++i;
    ++tuples;
    skip_ws();
    if (i < s.size()) {
      if (s[i] != ',') return false;
      ++i;
      skip_ws();
    }
  }
  *count = tuples;
  return true;
}

}  // namespace

std::string FormatWaypoints(const double* xyz, int n) {
  std::string out;
  for (int i = 0; i < n; ++i) {
    if (i) out += ", ";
    out += "(" + Fixed2(xyz[3 * i]) + ", " + Fixed2(xyz[3 * i + 1]) + ", " + Fixed2(xyz[3 * i + 2]) + ")";
  }
  return out;
}

std::string FormatRounded(double v) {
  const double r = std::strtod(Fixed2(v).c_str(), nullptr);
  std::string s = fmt::format("{}", r);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";  // Python writes 3.0, not 3
  return s;
}

std::string FormatRecordLine(const ExportRecord& r) {
  std::string out = "{\"token\": [";
  AppendJsonString(r.token, &out);
  out += "], \"command\": ";
  AppendJsonString("<" + r.command + ">", &out);
  out += ", \"wp_past\": ";
  AppendJsonString(FormatWaypoints(r.wp_past, kNumPast), &out);
  out += ", \"wp_future\": ";
  AppendJsonString(FormatWaypoints(r.wp_future, kNumFuture), &out);
  out += ", \"vel_val\": " + FormatRounded(r.speed_mps);
  out += ", \"acc_val\": [" + FormatRounded(r.accel_mps2[0]) + ", " + FormatRounded(r.accel_mps2[1]) + "]";
  out += ", \"yr_val\": " + FormatRounded(r.yaw_rate_rps);
  out += ", \"image_paths\": [";
  for (size_t i = 0; i < r.image_paths.size(); ++i) {
    if (i) out += ", ";
    AppendJsonString(r.image_paths[i], &out);
  }
  out += "]";
  if (!r.action_future.empty()) {
    std::string actions;
    for (size_t i = 0; i < r.action_future.size(); ++i) {
      actions += fmt::format("{}({:.4f}, {:.4f})", i ? ", " : "", r.action_future[i][0], r.action_future[i][1]);
    }
    out += ", \"action_future\": ";
    AppendJsonString(actions, &out);
  }
  if (r.reason) {
    out += ", \"reasons\": [";
    AppendJsonString(*r.reason, &out);
    out += "]";
  }
  out += "}\n";
  return out;
}

Status ExportOptions::Check() const {
  if (clips_path.empty()) return Status::InvalidArgument("export-navidrive: --clips is required");
  if (out_path.empty()) return Status::InvalidArgument("export-navidrive: --out is required");
  return Status::Ok();
}

namespace {

// actions_future of every row, row-aligned with the clips.
Result<std::vector<std::vector<std::array<double, 2>>>> ReadActionLists(const std::string& path,
                                                                         const std::vector<std::string>& clip_tokens,
                                                                         const std::string& clips_path) {
  NAVI_ASSIGN_OR_RETURN(ActionRows rows, ReadActions(path));
  NAVI_RETURN_IF_ERROR(CheckRowAligned(clip_tokens, clips_path, rows.tokens, path));
  return std::move(rows.pairs);
}

// The string column of a row-aligned shard, or nothing when no path is given.
Result<std::vector<std::optional<std::string>>> ReadAligned(const std::string& path, std::string_view kind,
                                                            std::string_view column,
                                                            const std::vector<std::string>& clip_tokens,
                                                            const std::string& clips_path) {
  if (path.empty()) return std::vector<std::optional<std::string>>{};
  return ReadAlignedStrings(path, kind, column, clip_tokens, clips_path);
}

ExportRecord ClipRecord(const ClipsBatch& batch, int64_t i) {
  ExportRecord rec;
  rec.token = std::string(batch.token[i]);
  rec.wp_past = batch.wp_past.row(i);
  rec.wp_future = batch.wp_future.row(i);
  rec.speed_mps = batch.speed_mps[i];
  rec.accel_mps2[0] = batch.accel_mps2.at(i, 0);
  rec.accel_mps2[1] = batch.accel_mps2.at(i, 1);
  rec.yaw_rate_rps = batch.yaw_rate_rps[i];
  if (batch.image_paths) {
    for (int64_t k = 0; k < batch.image_paths->size(i); ++k) rec.image_paths.emplace_back(batch.image_paths->entry(i, k));
  }
  return rec;
}

}  // namespace

Status ExportNavidrive(const ExportOptions& o) {
  NAVI_RETURN_IF_ERROR(o.Check());
  NAVI_ASSIGN_OR_RETURN(auto clips, ClipsReader::Open(o.clips_path));
  NAVI_ASSIGN_OR_RETURN(const std::vector<std::string> tokens, clips->ReadTokens());
  NAVI_ASSIGN_OR_RETURN(auto commands, ReadAligned(o.commands_path, "commands", "command", tokens, o.clips_path));
  NAVI_ASSIGN_OR_RETURN(auto reasons, ReadAligned(o.reasons_path, "reasons", "text", tokens, o.clips_path));
  std::vector<std::vector<std::array<double, 2>>> actions;
  if (!o.actions_path.empty()) {
    NAVI_ASSIGN_OR_RETURN(actions, ReadActionLists(o.actions_path, tokens, o.clips_path));
  }

  NAVI_ASSIGN_OR_RETURN(auto file, AtomicFile::Create(o.out_path));
  int64_t row = 0;
  for (int b = 0; b < clips->num_batches(); ++b) {
    NAVI_ASSIGN_OR_RETURN(ClipsBatch batch, clips->ReadBatch(b));
    for (int64_t i = 0; i < batch.num_rows; ++i, ++row) {
      ExportRecord rec = ClipRecord(batch, i);
      if (!commands.empty()) {
        rec.command = commands[row].value_or("");
      } else {
        rec.command = command::CommandName(
            command::ClassifyEndpoint(rec.wp_future[kEndpointX], rec.wp_future[kEndpointY], {}));
      }
      if (!actions.empty()) rec.action_future = actions[row];
      if (!reasons.empty()) rec.reason = reasons[row];
      NAVI_RETURN_IF_ERROR(file->Write(FormatRecordLine(rec)));
    }
  }
  NAVI_RETURN_IF_ERROR(file->Commit());
  log::Info("{}: {} records", o.out_path, row);
  return Status::Ok();
}

Status ImportOptions::Check() const {
  if (jsonl_path.empty()) return Status::InvalidArgument("import-navidrive: give the JSONL file");
  if (out_dir.empty()) return Status::InvalidArgument("import-navidrive: --out DIR is required");
  return Status::Ok();
}

namespace {

using simdjson::ondemand::value;

// The required fields a record has shown so far.
struct SeenFields {
  bool token = false, command = false, past = false, future = false, vel = false, acc = false, yr = false;
};

Status Bad(std::string_view key, simdjson::error_code e) {
  return Status::InvalidData("field '{}': {}", key, simdjson::error_message(e));
}

// A 1-element list in the released files; a plain string is accepted too. The last element is
// the current keyframe's.
Status ParseToken(value& v, NavidriveRecord* rec, SeenFields* seen) {
  simdjson::ondemand::json_type type;
  if (auto e = v.type().get(type)) return Bad("token", e);
  std::string_view s;
  if (type == simdjson::ondemand::json_type::array) {
    simdjson::ondemand::array a;
    if (auto e = v.get_array().get(a)) return Bad("token", e);
    int n = 0;
    for (auto item : a) {
      if (auto e = item.get_string().get(s)) return Bad("token", e);
      ++n;
    }
    if (n == 0) return Status::InvalidData("field 'token': empty list");
  } else if (auto e = v.get_string().get(s)) {
    return Bad("token", e);
  }
  rec->token = std::string(s);
  seen->token = !rec->token.empty();
  return Status::Ok();
}

Status ParseCommandField(value& v, NavidriveRecord* rec, SeenFields* seen, std::string* why) {
  std::string_view s;
  if (auto e = v.get_string().get(s)) return Bad("command", e);
  *why = "unknown command";
  NAVI_ASSIGN_OR_RETURN(command::Command c, command::ParseCommand(s));
  rec->command = std::string(command::CommandName(c));
  seen->command = true;
  return Status::Ok();
}

// "(x, y, yaw), ..." with exactly kNumPast or kNumFuture tuples.
Status ParseWaypoints(std::string_view key, value& v, NavidriveRecord* rec, SeenFields* seen) {
  std::string_view s;
  if (auto e = v.get_string().get(s)) return Bad(key, e);
  const bool past = key == "wp_past";
  const int want = past ? kNumPast : kNumFuture;
  double buf[kFutureWidth];
  int n = 0;
  if (!ParseTuples(s, kValuesPerWaypoint, buf, &n, want) || n != want) {
    return Status::InvalidData("field '{}': expected {} (x, y, yaw) tuples", key, want);
  }
  std::copy(buf, buf + kValuesPerWaypoint * want, past ? rec->wp_past.data() : rec->wp_future.data());
  (past ? seen->past : seen->future) = true;
  return Status::Ok();
}

Status ParseAccel(value& v, NavidriveRecord* rec, SeenFields* seen) {
  simdjson::ondemand::array a;
  if (auto e = v.get_array().get(a)) return Bad("acc_val", e);
  int n = 0;
  for (auto item : a) {
    double d;
    if (auto e = item.get_double().get(d)) return Bad("acc_val", e);
    if (n < 2) rec->acc_val[n] = d;
    ++n;
  }
  if (n != 2) return Status::InvalidData("field 'acc_val': expected 2 numbers, got {}", n);
  seen->acc = true;
  return Status::Ok();
}

Status ParseActionFuture(value& v, NavidriveRecord* rec) {
  std::string_view s;
  if (auto e = v.get_string().get(s)) return Bad("action_future", e);
  double buf[2 * 64];
  int n = 0;
  if (!ParseTuples(s, 2, buf, &n, 64)) return Status::InvalidData("field 'action_future': expected (a, k) tuples");
  rec->action_future.resize(n);
  for (int i = 0; i < n; ++i) rec->action_future[i] = {buf[2 * i], buf[2 * i + 1]};
  return Status::Ok();
}

Status ParseImagePaths(value& v, NavidriveRecord* rec) {
  simdjson::ondemand::array a;
  if (auto e = v.get_array().get(a)) return Bad("image_paths", e);
  for (auto item : a) {
    std::string_view s;
    if (auto e = item.get_string().get(s)) return Bad("image_paths", e);
    rec->image_paths.emplace_back(s);
  }
  return Status::Ok();
}

// A list of texts (joined by a blank line) or one text; anything else is no reason.
Status ParseReasons(value& v, NavidriveRecord* rec) {
  simdjson::ondemand::json_type type;
  if (auto e = v.type().get(type)) return Bad("reasons", e);
  std::string_view s;
  if (type == simdjson::ondemand::json_type::array) {
    simdjson::ondemand::array a;
    if (auto e = v.get_array().get(a)) return Bad("reasons", e);
    std::string joined;
    int n = 0;
    for (auto item : a) {
      if (auto e = item.get_string().get(s)) return Bad("reasons", e);
      joined += (n++ ? "\n\n" : "") + std::string(s);
    }
    if (n) rec->reason = std::move(joined);
  } else if (type == simdjson::ondemand::json_type::string) {
    if (auto e = v.get_string().get(s)) return Bad("reasons", e);
    rec->reason = std::string(s);
  }
  return Status::Ok();
}

// One field of a record; fields the layout does not know are skipped.
Status ParseField(std::string_view key, value& v, NavidriveRecord* rec, SeenFields* seen, std::string* why) {
  if (key == "token") return ParseToken(v, rec, seen);
  if (key == "command") return ParseCommandField(v, rec, seen, why);
  if (key == "wp_past" || key == "wp_future") return ParseWaypoints(key, v, rec, seen);
  if (key == "vel_val" || key == "yr_val") {
    const bool vel = key == "vel_val";
    if (auto e = v.get_double().get(vel ? rec->vel_val : rec->yr_val)) return Bad(key, e);
    (vel ? seen->vel : seen->yr) = true;
    return Status::Ok();
  }
  if (key == "acc_val") return ParseAccel(v, rec, seen);
  if (key == "action_future") return ParseActionFuture(v, rec);
  if (key == "image_paths") return ParseImagePaths(v, rec);
  if (key == "reasons") return ParseReasons(v, rec);
  return Status::Ok();
}

Status CheckRequired(const SeenFields& seen, std::string* why) {
  for (const auto& [has, name] : {std::pair{seen.token, "token"}, {seen.command, "command"}, {seen.past, "wp_past"},
                                  {seen.future, "wp_future"}, {seen.vel, "vel_val"}, {seen.acc, "acc_val"},
                                  {seen.yr, "yr_val"}}) {
    if (!has) {
      *why = fmt::format("missing {}", name);
      return Status::InvalidData("missing field '{}'", name);
    }
  }
  why->clear();
  return Status::Ok();
}

}  // namespace

Status ParseNavidriveLine(std::string_view line, NavidriveRecord* rec, std::string* why) {
  thread_local simdjson::ondemand::parser parser;
  simdjson::padded_string padded(line);
  simdjson::ondemand::document doc;
  simdjson::ondemand::object obj;
  *why = "malformed JSON";
  if (auto e = parser.iterate(padded).get(doc)) return Status::InvalidData("{}", simdjson::error_message(e));
  if (auto e = doc.get_object().get(obj)) return Status::InvalidData("{}", simdjson::error_message(e));
  SeenFields seen;
  for (auto field_result : obj) {
    simdjson::ondemand::field field;
    *why = "malformed JSON";
    if (auto e = std::move(field_result).get(field)) return Status::InvalidData("{}", simdjson::error_message(e));
    std::string_view key;
    if (auto e = field.unescaped_key().get(key)) return Status::InvalidData("{}", simdjson::error_message(e));
    *why = fmt::format("malformed {}", key);
    NAVI_RETURN_IF_ERROR(ParseField(key, field.value(), rec, &seen, why));
  }
  return CheckRequired(seen, why);
}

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

}  // namespace

namespace {

// The usable records of the file, in order; the unusable ones counted in `stats` by reason.
Result<std::vector<NavidriveRecord>> ReadRecords(const std::string& path, const std::string& text, ImportStats* stats) {
  std::vector<NavidriveRecord> records;
  std::unordered_set<std::string> seen;
  size_t pos = 0;
  int64_t line_no = 0;
  int64_t logged = 0;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    std::string_view line(text.data() + pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string_view::npos) continue;
    ++stats->lines;
    NavidriveRecord rec;
    std::string why;
    Status st = ParseNavidriveLine(line, &rec, &why);
    if (st.ok() && !seen.insert(rec.token).second) {
      why = "duplicate token";
      st = Status::InvalidData("token {} appeared before", rec.token);
    }
    if (!st.ok()) {
      ++stats->unusable[why];
      if (logged++ < 5) log::Warn("{}:{}: unusable row ({}): {}", path, line_no, why, st.message());
      continue;
    }
    records.push_back(std::move(rec));
  }
  stats->rows = static_cast<int64_t>(records.size());
  return records;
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

  Status Open(const std::string& out_dir, const std::string& input_hash);
  Status Append(const NavidriveRecord& r);
  Status Finish();
};

constexpr char kImportParams[] = "{\"source\": \"navidrive-jsonl\"}";

Status ImportWriters::Open(const std::string& out_dir, const std::string& input_hash) {
  auto stamp = [&](shard::ShardMetadata* meta) {
    meta->params_json = kImportParams;
    meta->input_hashes = {{"navidrive_jsonl", input_hash}};
  };
  auto open = [&](const char* kind) -> Result<std::unique_ptr<shard::ShardWriter>> {
    NAVI_ASSIGN_OR_RETURN(const shard::DeclaredSchema* d, shard::FindDeclaredSchema(kind));
    shard::Schema schema = d->ToSchema();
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
  NAVI_ASSIGN_OR_RETURN(actions, open("actions"));
  return Status::Ok();
}

Status ImportWriters::Append(const NavidriveRecord& r) {
  const std::vector<std::optional<std::string_view>> paths(r.image_paths.begin(), r.image_paths.end());
  ClipsRow row;
  row.token = r.token;
  row.scene_name = "";  // the records carry no scene name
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
  return actions->EndRows(1);
}

Status ImportWriters::Finish() {
  NAVI_RETURN_IF_ERROR(clips->Finish());
  NAVI_RETURN_IF_ERROR(commands->Finish());
  NAVI_RETURN_IF_ERROR(reasons->Finish());
  return actions->Finish();
}

}  // namespace

Status ImportNavidrive(const ImportOptions& o, ImportStats* stats_out) {
  NAVI_RETURN_IF_ERROR(o.Check());
  NAVI_ASSIGN_OR_RETURN(std::string text, ReadFileToString(o.jsonl_path));
  NAVI_ASSIGN_OR_RETURN(std::string input_hash, HashFile(o.jsonl_path));
  ImportStats stats;
  NAVI_ASSIGN_OR_RETURN(const std::vector<NavidriveRecord> records, ReadRecords(o.jsonl_path, text, &stats));
  int64_t unusable = 0;
  const std::string reasons = UnusableSummary(stats, &unusable);
  if (records.empty()) {
    return Status::InvalidData("{}: no usable rows out of {} ({})", o.jsonl_path, stats.lines,
                               reasons.empty() ? "empty file" : reasons);
  }

  // The four shards appear together or not at all: a failed or killed run leaves none of them.
  NAVI_ASSIGN_OR_RETURN(auto outputs, AtomicFileSet::Create(o.out_dir));
  ImportWriters writers;
  NAVI_RETURN_IF_ERROR(writers.Open(outputs->path(), input_hash));
  Progress progress("importing records", stats.rows, "records");
  for (const NavidriveRecord& r : records) {
    NAVI_RETURN_IF_ERROR(writers.Append(r));
    progress.Add(1);
  }
  NAVI_RETURN_IF_ERROR(writers.Finish());
  NAVI_RETURN_IF_ERROR(outputs->Commit());
  progress.Finish();
  log::Info("imported {} of {} records from {} into {}/{{clips,commands,reasons,actions}}.arrow; {} unusable{}{}{}",
            stats.rows, stats.lines, o.jsonl_path, o.out_dir, unusable, unusable ? " (" : "", reasons,
            unusable ? ")" : "");
  if (stats_out) *stats_out = stats;
  return Status::Ok();
}

}  // namespace navidrive::release
