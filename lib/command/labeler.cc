#include "command/labeler.h"

#include <cmath>

#include <fmt/core.h>

#include "clip/clips_shard.h"
#include "nusc/geometry.h"
#include "shard/declared.h"
#include "shard/writer.h"
#include "util/cli.h"
#include "util/hash.h"
#include "util/json.h"
#include "util/logging.h"
#include "util/progress.h"

namespace navidrive::command {

Result<Source> ParseSource(std::string_view text) {
  if (text == "endpoint") return Source::kEndpoint;
  if (text == "past-heading") return Source::kPastHeading;
  return Status::InvalidArgument("--source '{}': expected endpoint or past-heading", text);
}

std::string_view SourceName(Source s) { return s == Source::kEndpoint ? "endpoint" : "past-heading"; }

Status LabelerOptions::Check() const {
  if (clips_path.empty()) {
    return Status::InvalidArgument("--clips is required");
  }
  if (out_path.empty()) {
    return Status::InvalidArgument("--out is required");
  }
  return thresholds.Check();
}

std::string FormatHistogram(const std::array<int64_t, kNumCommands>& h) {
  int64_t total = 0;
  for (int64_t n : h) total += n;
  std::string out;
  for (int i = 0; i < kNumCommands; ++i) {
    out += fmt::format("  {:<16} {:>8} ({:5.1f} %)\n", kCommandNames[i], h[i], total ? 100.0 * h[i] / total : 0.0);
  }
  return out;
}

namespace {

Result<std::unique_ptr<shard::ShardWriter>> OpenCommandsWriter(const LabelerOptions& o) {
  NAVI_ASSIGN_OR_RETURN(const shard::DeclaredSchema* declared, shard::FindDeclaredSchema("commands"));
  shard::Schema schema = declared->ToSchema();
  shard::ShardMetadata meta = declared->BaseMetadata("command-labeler");
  meta.params_json = DumpSpaced(Json{{"source", SourceName(o.source)},
                                     {"stop_x_m", o.thresholds.stop_x_m},
                                     {"slight_y_m", o.thresholds.slight_y_m},
                                     {"hard_y_m", o.thresholds.hard_y_m},
                                     {"round_decimals", o.thresholds.round_decimals}});
  NAVI_ASSIGN_OR_RETURN(std::string clips_hash, HashFile(o.clips_path));
  meta.input_hashes = {{"clips", clips_hash}};
  meta.StampOnto(&schema);
  return shard::ShardWriter::Open(o.out_path, schema);
}

Command Classify(const LabelerOptions& o, const clip::ClipsBatch& batch, int64_t i) {
  if (o.source == Source::kPastHeading) return ClassifyPastHeading(batch.wp_past.row(i), o.thresholds);
  const double* future = batch.wp_future.row(i);
  return ClassifyEndpoint(future[clip::kEndpointX], future[clip::kEndpointY], o.thresholds);
}

// The values the rule reads must be numbers: a NaN compares false against every threshold and
// would fall through to Hard_Right, and a coordinate no road holds has no meaning to label.
Status CheckRuleInputs(const LabelerOptions& o, const clip::ClipsBatch& batch, int64_t i) {
  const bool past = o.source == Source::kPastHeading;
  const clip::Float64Rows& rows = past ? batch.wp_past : batch.wp_future;
  const int begin = past ? 0 : clip::kEndpointX;
  const int end = past ? clip::kPastWidth : clip::kEndpointY + 1;
  bool usable = rows.IsValid(i);
  for (int k = begin; usable && k < end; ++k) {
    const double v = rows.at(i, k);
    const bool position = k % clip::kValuesPerWaypoint != 2;
    usable = std::isfinite(v) && (!position || std::abs(v) <= nusc::kMaxCoordinateM);
  }
  if (usable) return Status::Ok();
  return Status::InvalidData("{}: row {} (token {}): {} is null, not finite or beyond {} m: no command can be derived",
                             o.clips_path, batch.first_row + i, batch.token[i],
                             past ? "wp_past" : "the wp_future endpoint", nusc::kMaxCoordinateM);
}

}  // namespace

Status RunLabeler(const LabelerOptions& o, LabelerStats* stats_out) {
  NAVI_RETURN_IF_ERROR(o.Check());
  NAVI_ASSIGN_OR_RETURN(auto reader, clip::ClipsReader::Open(o.clips_path));
  NAVI_ASSIGN_OR_RETURN(auto writer, OpenCommandsWriter(o));
  auto& out_token = writer->column<shard::StringBuilder>("token");
  auto& out_command = writer->column<shard::StringBuilder>("command");

  LabelerStats stats;
  Progress progress("labeling clips", reader->num_rows(), "clips");
  for (int b = 0; b < reader->num_batches(); ++b) {
    NAVI_ASSIGN_OR_RETURN(clip::ClipsBatch batch, reader->ReadBatch(b));
    for (int64_t i = 0; i < batch.num_rows; ++i) {
      NAVI_RETURN_IF_ERROR(CheckRuleInputs(o, batch, i));
      const Command c = Classify(o, batch, i);
      NAVI_RETURN_IF_ERROR(out_token.Append(batch.token[i]));
      NAVI_RETURN_IF_ERROR(out_command.Append(CommandName(c)));
      NAVI_RETURN_IF_ERROR(writer->EndRows(1));
      ++stats.histogram[static_cast<int>(c)];
      ++stats.rows;
    }
    progress.Add(batch.num_rows);
  }
  NAVI_RETURN_IF_ERROR(writer->Finish());
  progress.Finish();
  log::Info("wrote {} commands ({}) to {}; class histogram:\n{}", stats.rows, SourceName(o.source), o.out_path,
            FormatHistogram(stats.histogram));
  if (stats_out) *stats_out = stats;
  return Status::Ok();
}

}  // namespace navidrive::command
