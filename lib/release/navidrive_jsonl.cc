#include "release/navidrive_jsonl.h"

#include <cmath>
#include <cstdio>
#include <filesystem>

#include <fmt/core.h>

#include "clip/clips_shard.h"
#include "clip/row_shards.h"
#include "command/command.h"
#include "command/commands_shard.h"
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
  // The released order: action_past, then action_future.
  for (const auto& [key, pairs] : {std::pair{"action_past", &r.action_past}, std::pair{"action_future", &r.action_future}}) {
    if (pairs->empty()) continue;
    std::string text;
    for (size_t i = 0; i < pairs->size(); ++i) text += fmt::format("{}({:.4f}, {:.4f})", i ? ", " : "", (*pairs)[i][0], (*pairs)[i][1]);
    out += fmt::format(", \"{}\": ", key);
    AppendJsonString(text, &out);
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

// The actions shard (actions_future and, where it has them, actions_past), row-aligned with the
// clips; no rows when no path is given.
Result<ActionRows> ReadAlignedActions(const std::string& path, const std::vector<std::string>& clip_tokens,
                                      const std::string& clips_path) {
  if (path.empty()) return ActionRows{};
  NAVI_ASSIGN_OR_RETURN(ActionRows rows, ReadActions(path));
  NAVI_RETURN_IF_ERROR(CheckRowAligned(clip_tokens, clips_path, rows.tokens, path));
  return rows;
}

// The commands shard's names, row-aligned with the clips; nothing when no path is given.
Result<std::vector<std::string>> ReadCommandNames(const std::string& path, const std::vector<std::string>& clip_tokens,
                                                  const std::string& clips_path) {
  if (path.empty()) return std::vector<std::string>{};
  NAVI_ASSIGN_OR_RETURN(const command::CommandRows rows, command::ReadCommands(path));
  const std::vector<std::optional<std::string>> tokens(rows.tokens.begin(), rows.tokens.end());
  NAVI_RETURN_IF_ERROR(CheckRowAligned(clip_tokens, clips_path, tokens, path));
  std::vector<std::string> names;
  for (const command::Command c : rows.commands) names.emplace_back(command::CommandName(c));
  return names;
}

// The reasons shard's texts, row-aligned with the clips; nothing when no path is given.
Result<std::vector<std::optional<std::string>>> ReadReasonTexts(const std::string& path,
                                                                const std::vector<std::string>& clip_tokens,
                                                                const std::string& clips_path) {
  if (path.empty()) return std::vector<std::optional<std::string>>{};
  NAVI_ASSIGN_OR_RETURN(ReasonRows rows, ReadReasons(path));
  NAVI_RETURN_IF_ERROR(CheckRowAligned(clip_tokens, clips_path, rows.text.tokens, path));
  return std::move(rows.text.values);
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
  NAVI_ASSIGN_OR_RETURN(const auto commands, ReadCommandNames(o.commands_path, tokens, o.clips_path));
  NAVI_ASSIGN_OR_RETURN(const auto reasons, ReadReasonTexts(o.reasons_path, tokens, o.clips_path));
  NAVI_ASSIGN_OR_RETURN(const ActionRows actions, ReadAlignedActions(o.actions_path, tokens, o.clips_path));

  NAVI_ASSIGN_OR_RETURN(auto file, AtomicFile::Create(o.out_path));
  int64_t row = 0;
  for (int b = 0; b < clips->num_batches(); ++b) {
    NAVI_ASSIGN_OR_RETURN(ClipsBatch batch, clips->ReadBatch(b));
    for (int64_t i = 0; i < batch.num_rows; ++i, ++row) {
      ExportRecord rec = ClipRecord(batch, i);
      if (!commands.empty()) {
        rec.command = commands[row];
      } else {
        rec.command = command::CommandName(
            command::ClassifyEndpoint(rec.wp_future[kEndpointX], rec.wp_future[kEndpointY], {}));
      }
      if (!actions.pairs.empty()) rec.action_future = actions.pairs[row];
      if (!actions.past.empty()) rec.action_past = actions.past[row];
      if (!reasons.empty()) rec.reason = reasons[row];
      NAVI_RETURN_IF_ERROR(file->Write(FormatRecordLine(rec)));
    }
  }
  NAVI_RETURN_IF_ERROR(file->Commit());
  log::Info("{}: {} records", o.out_path, row);
  return Status::Ok();
}

}  // namespace navidrive::release
