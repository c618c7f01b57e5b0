// Internal to lib/driver: the predictions shard driver-sft predict writes — the declared columns
// (token, waypoints: K x 12 x (x, y)) plus candidate_text, candidate_logprob and parse_failures,
// with the run's parameters and input hashes in the metadata. A decode under a step bound also
// writes bound_hits (per clip: its decoded rows that had a token redrawn for the bound) and the
// bound in the params ("max_step_m"); an unbounded one writes neither, as before the bound.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "driver/sample/consensus.h"
#include "driver/options.h"
#include "driver/model/model_dir.h"
#include "shard/builder.h"
#include "shard/writer.h"
#include "util/status.h"

namespace navidrive::driver {

// The "params" metadata of a predictions shard: {"subcommand":"predict","k":..,...,"model":preset},
// then "ensemble" (the number of models) when there are several, and, when max_step_m > 0,
// "max_step_m" last.
std::string PredictParamsJson(const PredictOptions& o, const ModelConfig& model, double max_step_m = 0);

class PredictionsWriter {
 public:
  // models[0] is --model (its config's hash is the input hash "model"), the others an ensemble's
  // ("model_2", "model_3", ...).
  static Result<std::unique_ptr<PredictionsWriter>> Open(const PredictOptions& o, std::span<const ModelDir> models);

  // One clip: the candidates' texts and log-probs (none for a model that writes no text) and
  // their waypoints; bound_hits is written when the shard has the column.
  Status AppendRow(const std::string& token, const std::vector<std::string>& texts,
                   const std::vector<double>& logprobs, const std::vector<Pairs>& waypoints, int32_t parse_failures,
                   int32_t bound_hits = 0);
  Status Finish() { return writer_->Finish(); }

 private:
  explicit PredictionsWriter(std::unique_ptr<shard::ShardWriter> writer);

  std::unique_ptr<shard::ShardWriter> writer_;
  shard::StringBuilder& token_;
  shard::ListBuilder& waypoints_;
  shard::FixedSizeListBuilder& candidate_;
  shard::ListBuilder& text_;
  shard::StringBuilder& text_item_;
  shard::ListBuilder& logprob_;
  shard::NumericBuilder<double>& logprob_item_;
  shard::NumericBuilder<int32_t>& failures_;
  shard::NumericBuilder<int32_t>* bound_hits_ = nullptr;
};

}  // namespace navidrive::driver
