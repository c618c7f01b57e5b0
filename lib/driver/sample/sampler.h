// Internal to lib/driver (includes libtorch): the KV-cached decoder. A batch of prompts is run
// through the LM once (prefill), and then every step feeds the rows' last tokens through the
// model and picks each unfinished row's next token from the logits (PickStep, token_pick.h), the
// output grammar masking what may follow, until every row has written </s> or the grammar's
// longest answer. With a step bound (grammar.h StepBound), a drawn token that would take a
// waypoint farther than the bound from the one before is drawn again among those that do not
// (token_pick.h PickToken); the rows count their redraws.
//
// Two ways to run the step over the rows_per_prompt rows of one prompt, which share its keys and
// values:
//   reference: the prompt's keys / values are repeated for every row, and each row's attention
//     is its own matrix-vector product over them: the model's own forward pass (the first
//     implementation, kept as the check of the other).
//   shared_prefix (CPU): the prompt's keys / values are kept once per prompt, and the step is
//     written out by hand over buffers the sampler keeps from batch to batch (shared_step.h):
//     the attention of a prompt's rows reads each of its keys once per block of rows
//     (attention_loops.h); only the generated keys / values are per row. The same model and the same random draws; the logits
//     differ from the reference in their last bits (another summation order), which once in a
//     while flips a draw.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "driver/data/grammar.h"
#include "driver/model/batch.h"
#include "driver/sample/shared_step.h"
#include "driver/sample/token_pick.h"

namespace navidrive::driver {

struct SamplerOptions {
  int rows_per_prompt = 1;
  bool greedy_first = false;  // row 0 of each prompt is the greedy decode
  bool constrained = true;    // grammar-constrained
  bool shared_prefix = true;  // the prompt's keys / values once per prompt (see above)
  PickOptions pick;
  uint64_t seed = 0;
  // The index of a prompt's first row in its clip's samples (row k draws with the RNG of index
  // first_row + k): an ensemble's models take consecutive ranges (lm_predict.cc).
  int first_row = 0;
  double max_step_m = 0;  // > 0: the step bound (constrained decodes only) over the target's numbers
  Target target = Target::kWaypoints;
};

class Sampler {
 public:
  // The model, tokenizer and grammar must outlive the sampler.
  Sampler(DriverLM model, const Tokenizer& tok, OutputGrammar* grammar, SamplerOptions options, torch::Device device);

  // Most tokens one row may generate (</s> included): the grammar's longest answer and </s>.
  int max_new_tokens() const { return max_new_; }
  // Tokens picked so far, over all Decode calls.
  int64_t generated_tokens() const { return generated_; }

  // rows_per_prompt rows for each prompt of `b` (on the device; row r belongs to prompt
  // r / rows_per_prompt); prompt_len[i] is prompt i's length without padding and tokens[i] its
  // clip token, which seeds the rows' RNGs; speeds_mps[i] its clip's speed, where action targets
  // start the step bound's integration (may be empty for waypoint targets).
  std::vector<DecodeRow> Decode(const Batch& b, const std::vector<int64_t>& prompt_len,
                                const std::vector<std::string>& tokens, const std::vector<double>& speeds_mps = {});

 private:
  // The decoder's tensors between steps.
  struct Step {
    std::vector<LayerCache> cache;  // reference: every row's keys / values
    torch::Tensor logits;           // [R, V] of the rows' next token
    torch::Tensor valid;            // reference: [R, keys so far]
    std::vector<int64_t> next_pos;
  };
  Step Prefill(const Batch& b, const std::vector<int64_t>& prompt_len);
  std::vector<DecodeRow> StartRows(const std::vector<std::string>& tokens, const std::vector<double>& speeds_mps) const;
  // One pick per unfinished row; next[r]: the token fed back (</s> for finished rows). False when
  // every row is finished.
  bool PickStep(const torch::Tensor& logits, std::vector<DecodeRow>* rows, std::vector<int64_t>* next);
  // The model step over the picked tokens.
  void Advance(const std::vector<int64_t>& next, Step* s);

  DriverLM model_;
  const Tokenizer& tok_;
  OutputGrammar* grammar_;
  SamplerOptions options_;
  std::optional<StepBound> bound_;
  torch::Device device_;
  int max_new_;
  int64_t generated_ = 0;
  std::unique_ptr<SharedStep> shared_;  // shared_prefix: the step, started on each batch by Prefill
};

}  // namespace navidrive::driver
