#include "driver/sample/predictions_writer.h"

#include <cmath>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "shard/declared.h"
#include "util/hash.h"

namespace navidrive::driver {

namespace {

// A double as fmt's "{}" spells it, which the params of earlier versions were written with:
// integral values without a fraction ("1", where nlohmann writes "1.0"), others as nlohmann's
// shortest round-trip digits (the same text for the values these options take; the test
// compares both spellings over a grid of them).
nlohmann::ordered_json ShortestNumber(double v) {
  if (std::isfinite(v) && v == std::floor(v) && std::abs(v) < 1e15) return static_cast<int64_t>(v);
  return v;
}

constexpr char kBoundHits[] = "bound_hits";

shard::Schema PredictionsSchema(const shard::DeclaredSchema& declared, bool bounded) {
  shard::Schema schema = declared.ToSchema();
  using shard::DataType;
  schema.fields.push_back({"candidate_text", DataType::List(DataType::Utf8()), false, {}});
  schema.fields.push_back({"candidate_logprob", DataType::List(DataType::Float64()), false, {}});
  schema.fields.push_back({"parse_failures", DataType::Int32(), false, {}});
  if (bounded) schema.fields.push_back({kBoundHits, DataType::Int32(), false, {}});
  return schema;
}

}  // namespace

std::string PredictParamsJson(const PredictOptions& o, const ModelConfig& model, double max_step_m) {
  nlohmann::ordered_json j;
  j["subcommand"] = "predict";
  j["k"] = o.k;
  j["greedy_first"] = o.samples == 0 && o.greedy_first;
  j["samples"] = o.samples;
  j["temperature"] = ShortestNumber(o.temperature);
  j["top_p"] = ShortestNumber(o.top_p);
  j["constrained"] = o.constrained;
  j["stride"] = o.stride;
  j["seed"] = o.seed;
  j["model"] = PresetName(model.preset);
  if (o.no_reason) j["reason"] = false;
  if (!o.ensemble.empty()) j["ensemble"] = o.ensemble.size() + 1;
  if (max_step_m > 0) j["max_step_m"] = ShortestNumber(max_step_m);
  return j.dump();
}

Result<std::unique_ptr<PredictionsWriter>> PredictionsWriter::Open(const PredictOptions& o,
                                                                    std::span<const ModelDir> models) {
  const ModelDir& saved = models.front();
  NAVI_ASSIGN_OR_RETURN(const shard::DeclaredSchema* declared, shard::FindDeclaredSchema("predictions"));
  const double max_step_m = DecodeMaxStepM(o, saved);
  shard::Schema schema = PredictionsSchema(*declared, max_step_m > 0);
  shard::ShardMetadata meta = declared->BaseMetadata("driver-sft");
  meta.params_json = PredictParamsJson(o, saved.model, max_step_m);
  NAVI_ASSIGN_OR_RETURN(const std::string clips_hash, HashFile(o.shards.clips));
  meta.input_hashes = {{"clips", clips_hash}, {"model", HashBytes(saved.config_json)}};
  for (size_t m = 1; m < models.size(); ++m) {
    meta.input_hashes.push_back({fmt::format("model_{}", m + 1), HashBytes(models[m].config_json)});
  }
  meta.StampOnto(&schema);
  NAVI_ASSIGN_OR_RETURN(auto writer, shard::ShardWriter::Open(o.out_path, schema));
  return std::unique_ptr<PredictionsWriter>(new PredictionsWriter(std::move(writer)));
}

PredictionsWriter::PredictionsWriter(std::unique_ptr<shard::ShardWriter> writer)
    : writer_(std::move(writer)),
      token_(writer_->column<shard::StringBuilder>("token")),
      waypoints_(writer_->column<shard::ListBuilder>("waypoints")),
      candidate_(waypoints_.child_as<shard::FixedSizeListBuilder>()),
      text_(writer_->column<shard::ListBuilder>("candidate_text")),
      text_item_(text_.child_as<shard::StringBuilder>()),
      logprob_(writer_->column<shard::ListBuilder>("candidate_logprob")),
      logprob_item_(logprob_.child_as<shard::NumericBuilder<double>>()),
      failures_(writer_->column<shard::NumericBuilder<int32_t>>("parse_failures")) {
  for (const shard::Field& f : writer_->schema().fields) {
    if (f.name == kBoundHits) bound_hits_ = &writer_->column<shard::NumericBuilder<int32_t>>(kBoundHits);
  }
}

Status PredictionsWriter::AppendRow(const std::string& token, const std::vector<std::string>& texts,
                                    const std::vector<double>& logprobs, const std::vector<Pairs>& waypoints,
                                    int32_t parse_failures, int32_t bound_hits) {
  NAVI_RETURN_IF_ERROR(token_.Append(token));
  waypoints_.Append();
  text_.Append();
  logprob_.Append();
  for (size_t k = 0; k < texts.size(); ++k) {
    NAVI_RETURN_IF_ERROR(text_item_.Append(texts[k]));
    logprob_item_.Append(logprobs[k]);
  }
  for (const Pairs& xy : waypoints) candidate_.AppendValues(xy.data());
  failures_.Append(parse_failures);
  if (bound_hits_ != nullptr) bound_hits_->Append(bound_hits);
  return writer_->EndRows();
}

}  // namespace navidrive::driver
