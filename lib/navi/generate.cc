#include "navi/generate.h"

#include <optional>
#include <tuple>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "navi/clip_input.h"
#include "navi/navigator.h"
#include "shard/declared.h"
#include "shard/writer.h"
#include "util/file.h"
#include "util/hash.h"
#include "util/logging.h"

namespace navidrive::navi {

Status NaviGenOptions::Check() const {
  if (clips_path.empty()) return Status::InvalidArgument("--clips is required");
  if (out_path.empty()) return Status::InvalidArgument("--out is required");
  if (backend != Backend::kReplay && !replay_path.empty()) {
    return Status::InvalidArgument("--replay is only used with --backend replay");
  }
  NAVI_RETURN_IF_ERROR(CheckOutputsDistinct(
      {{"--out", out_path}},
      {{"--clips", clips_path}, {"--commands", commands_path}, {"--replay", replay_path}}));
  return NavigatorFor(backend).check(*this);
}

namespace {

using InputHashes = std::vector<std::pair<std::string, std::string>>;

// The clips of this --shard part, each with its command (from the commands shard, else the
// endpoint rule).
Result<LoadedClips> LoadShardClips(const NaviGenOptions& o) {
  ClipLoadOptions load;
  load.clips_path = o.clips_path;
  load.commands_path = o.commands_path;
  {
    // The row range needs the row count; ShardSpec::Range is a pure function of it.
    NAVI_ASSIGN_OR_RETURN(LoadedClips probe, LoadClips({o.clips_path, "", 0, 0}));
    std::tie(load.row_begin, load.row_end) = o.shard.Range(probe.total_rows);
  }
  NAVI_ASSIGN_OR_RETURN(LoadedClips loaded, LoadClips(load));
  log::Info("{}: rows [{}, {}) of {} ({}), command from the {}", o.clips_path, load.row_begin, load.row_end,
            loaded.total_rows, o.shard.ToString(), loaded.command_source);
  return loaded;
}

Result<InputHashes> ShardInputHashes(const NaviGenOptions& o) {
  InputHashes inputs;
  NAVI_ASSIGN_OR_RETURN(std::string clips_hash, HashFile(o.clips_path));
  inputs.emplace_back("clips", clips_hash);
  if (!o.commands_path.empty()) {
    NAVI_ASSIGN_OR_RETURN(std::string h, HashFile(o.commands_path));
    inputs.emplace_back("commands", h);
  }
  return inputs;
}

void CountRows(const std::vector<ClipInput>& clips, const std::vector<NaviRow>& rows, NaviGenStats* stats) {
  for (size_t i = 0; i < rows.size(); ++i) {
    stats->rows_with_text += rows[i].text ? 1 : 0;
    if (rows[i].error.empty()) continue;
    ++stats->rows_with_error;
    if (stats->first_errors.size() < 10) {
      stats->first_errors.push_back(fmt::format("row {} (token {}): {}", clips[i].row, clips[i].token, rows[i].error));
    }
  }
}

// nlohmann::json keeps its keys sorted, so each backend adds its own in any order and the bytes
// stay those of earlier shards. Not the shard spec, the endpoint or the concurrency: merged
// --shard parts equal an unsharded run byte for byte, and where the model ran does not change
// what it wrote.
std::string ParamsJson(Backend backend, const Navigator& navigator, const std::string& command_source) {
  nlohmann::json p = {{"backend", std::string(BackendName(backend))}, {"command_source", command_source}};
  navigator.AddParams(&p);
  return p.dump();
}

Result<shard::Schema> ReasonsSchema(const std::string& params_json, const InputHashes& inputs) {
  using shard::DataType;
  NAVI_ASSIGN_OR_RETURN(const shard::DeclaredSchema* declared, shard::FindDeclaredSchema("reasons"));
  shard::Schema schema = declared->ToSchema();
  auto add = [&](std::string name, DataType type, bool nullable, std::string description) {
    schema.fields.push_back(shard::Field{std::move(name), std::move(type), nullable, {{"description", std::move(description)}}});
  };
  add("perception", DataType::Utf8(), true, "the Perception section of text; null when absent");
  add("action", DataType::Utf8(), true, "the Action section of text; null when absent");
  add("reasoning", DataType::Utf8(), true, "the Reasoning section of text; null when absent");
  add("raw", DataType::Utf8(), true, "the reply as the backend gave it");
  add("backend", DataType::Utf8(), false, BackendNameList());
  add("error", DataType::Utf8(), true, "why this row has no (complete) reasoning; null when none");
  add("samples", DataType::List(DataType::Utf8(), true), false,
      "every reply for this clip (openai --samples N); null items for failed samples");
  add("prompt_tokens", DataType::Int64(), false, "prompt tokens the server reported, over all samples");
  add("completion_tokens", DataType::Int64(), false, "completion tokens the server reported, over all samples");
  shard::ShardMetadata meta = declared->BaseMetadata("navi-gen");
  meta.params_json = params_json;
  meta.input_hashes = inputs;
  meta.StampOnto(&schema);
  return schema;
}

Status Put(shard::StringBuilder& b, const std::optional<std::string>& v) {
  if (!v) {
    b.AppendNull();
    return Status::Ok();
  }
  return b.Append(*v);
}

Status AppendRow(shard::ShardWriter& writer, const std::string& token, const NaviRow& r, std::string_view backend) {
  auto text = [&](const char* name) -> shard::StringBuilder& { return writer.column<shard::StringBuilder>(name); };
  NAVI_RETURN_IF_ERROR(text("token").Append(token));
  NAVI_RETURN_IF_ERROR(Put(text("text"), r.text));
  NAVI_RETURN_IF_ERROR(Put(text("perception"), r.perception));
  NAVI_RETURN_IF_ERROR(Put(text("action"), r.action));
  NAVI_RETURN_IF_ERROR(Put(text("reasoning"), r.reasoning));
  NAVI_RETURN_IF_ERROR(Put(text("raw"), r.raw));
  NAVI_RETURN_IF_ERROR(text("backend").Append(backend));
  NAVI_RETURN_IF_ERROR(Put(text("error"), r.error.empty() ? std::nullopt : std::optional<std::string>(r.error)));
  auto& samples = writer.column<shard::ListBuilder>("samples");
  samples.Append();
  for (const auto& s : r.samples) NAVI_RETURN_IF_ERROR(Put(samples.child_as<shard::StringBuilder>(), s));
  writer.column<shard::NumericBuilder<int64_t>>("prompt_tokens").Append(r.prompt_tokens);
  writer.column<shard::NumericBuilder<int64_t>>("completion_tokens").Append(r.completion_tokens);
  return writer.EndRows(1);
}

Status WriteReasons(const std::string& path, const shard::Schema& schema, const std::vector<ClipInput>& clips,
                    const std::vector<NaviRow>& rows, std::string_view backend) {
  NAVI_ASSIGN_OR_RETURN(auto writer, shard::ShardWriter::Open(path, schema));
  for (size_t i = 0; i < rows.size(); ++i) NAVI_RETURN_IF_ERROR(AppendRow(*writer, clips[i].token, rows[i], backend));
  return writer->Finish();
}

}  // namespace

Status RunNaviGen(const NaviGenOptions& o, NaviGenStats* stats_out) {
  NAVI_RETURN_IF_ERROR(o.Check());
  NAVI_ASSIGN_OR_RETURN(LoadedClips loaded, LoadShardClips(o));
  const std::vector<ClipInput>& clips = loaded.clips;
  NAVI_ASSIGN_OR_RETURN(InputHashes inputs, ShardInputHashes(o));
  NAVI_ASSIGN_OR_RETURN(std::unique_ptr<Navigator> navigator, NavigatorFor(o.backend).create(o));
  for (auto& input : navigator->InputHashes()) inputs.push_back(std::move(input));

  NaviGenStats stats;
  stats.rows = static_cast<int64_t>(clips.size());
  NAVI_ASSIGN_OR_RETURN(std::vector<NaviRow> rows, navigator->Generate(clips, &stats));
  CountRows(clips, rows, &stats);
  if (stats_out) *stats_out = stats;
  if (o.strict && stats.rows_with_error > 0) {
    return Status::InvalidData("--strict: {} of {} rows have errors, nothing written; first: {}", stats.rows_with_error,
                               stats.rows, stats.first_errors.front());
  }

  const std::string_view backend = BackendName(o.backend);
  NAVI_ASSIGN_OR_RETURN(const shard::Schema schema,
                   ReasonsSchema(ParamsJson(o.backend, *navigator, loaded.command_source), inputs));
  NAVI_RETURN_IF_ERROR(WriteReasons(o.out_path, schema, clips, rows, backend));
  log::Info("wrote {} rows ({} backend) to {}: {} with text, {} with an error{}{}", stats.rows, backend, o.out_path,
            stats.rows_with_text, stats.rows_with_error, stats.first_errors.empty() ? "" : "; first: ",
            stats.first_errors.empty() ? "" : stats.first_errors.front());
  if (!navigator->WritesText()) return Status::Ok();
  if (stats.rows > 0 && stats.rows_with_text == 0) {
    return Status::IOError("no row got any reasoning ({} written with every row's error); first: {}", o.out_path,
                           stats.first_errors.empty() ? "?" : stats.first_errors.front());
  }
  // Text on every row but an error on every row too (no reply had its sections): nothing usable.
  if (stats.rows > 0 && stats.rows_with_error == stats.rows) {
    return Status::IOError("every row has an error ({} written with them); first: {}", o.out_path,
                           stats.first_errors.empty() ? "?" : stats.first_errors.front());
  }
  return Status::Ok();
}

}  // namespace navidrive::navi
