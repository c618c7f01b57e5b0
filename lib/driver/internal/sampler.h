// Internal to lib/driver (includes libtorch): the KV-cached decoder. A batch of prompts is run
// through the LM once (prefill); its keys / values are repeated for the rows each prompt gets,
// and then every step feeds the rows' last tokens through the model (Advance) and picks each
// unfinished row's next token from the logits (PickStep, token_pick.h), the output grammar
// masking what may follow, until every row has written </s> or the grammar's longest answer.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

// navidrive headers first (see internal/model.h)
#include "driver/grammar.h"
#include "driver/internal/batch.h"
#include "driver/internal/token_pick.h"

namespace navidrive::driver {

struct SamplerOptions {
  int rows_per_prompt = 1;
  bool greedy_first = false;  // row 0 of each prompt is the greedy decode
  bool constrained = true;    // grammar-constrained
  PickOptions pick;
  uint64_t seed = 0;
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
  // clip token, which seeds the rows' RNGs.
  std::vector<DecodeRow> Decode(const Batch& b, const std::vector<int64_t>& prompt_len,
                                const std::vector<std::string>& tokens);

 private:
  // The decoder's tensors between steps.
  struct Step {
    std::vector<LayerCache> cache;
    torch::Tensor logits;  // [R, V] of the rows' next token
    torch::Tensor valid;   // [R, keys so far]
    std::vector<int64_t> next_pos;
  };
  Step Prefill(const Batch& b, const std::vector<int64_t>& prompt_len);
  std::vector<DecodeRow> StartRows(const std::vector<std::string>& tokens) const;
  // One pick per unfinished row; next[r]: the token fed back (</s> for finished rows). False when
  // every row is finished.
  bool PickStep(const torch::Tensor& logits, std::vector<DecodeRow>* rows, std::vector<int64_t>* next);
  // The model step over the picked tokens.
  void Advance(const std::vector<int64_t>& next, Step* s);

  DriverLM model_;
  const Tokenizer& tok_;
  OutputGrammar* grammar_;
  SamplerOptions options_;
  torch::Device device_;
  int max_new_;
  int64_t generated_ = 0;
};

}  // namespace navidrive::driver
