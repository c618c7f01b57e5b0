// Internal to lib/driver: the sampler's per-step choice for one decoded row — from that row's
// raw logits to the next token — apart from the model step that produces the logits (sampler.h).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "driver/data/grammar.h"
#include "driver/data/tokenizer.h"
#include "util/rng.h"

namespace navidrive::driver {

// The state of one decoded row (a candidate being written).
struct DecodeRow {
  std::vector<int> ids;  // generated tokens, </s> not included
  int state = 0;         // output-grammar state after ids
  bool done = false;     // </s> picked
  double logprob = 0;    // sum of the raw model log-probs of the picked tokens
  Rng rng;
  bool greedy = false;
  StepBound::Row bound;   // the step bound's view of ids (when the decode is bounded)
  int bound_redraws = 0;  // picks whose first draw would have crossed the bound
};

// The RNG seed of decoded row k of the clip `token`: per row, so batching does not change it.
uint64_t SeedFor(uint64_t seed, const std::string& token, int k);

struct PickOptions {
  double temperature = 0.7;
  double top_p = 0.8;
  // Off: *logprob_raw is left 0 and the full-vocabulary normalizer is not computed (predict
  // --samples rescores its consensus candidates instead of summing the picks).
  bool logprob = true;
};

// The step bound of a decode and the spellings of the tokens it reads (both outlive the picks).
struct PickBound {
  const StepBound* bound = nullptr;  // null: unbounded
  const Tokenizer* tokenizer = nullptr;
};

// Picks the next token from raw logits [vocab]: specials other than </s> are out and, when
// `allowed_ids` is given, every token but those (ascending ids, OutputGrammar::AllowedIds); then
// the row's greedy choice, or nucleus sampling at the temperature from the row's RNG.
// With a step bound, a pick that would leave no completion within it is replaced: the choice is
// made again (greedy: the largest; sampled: one more draw from the row's RNG, the nucleus taken
// over them) among the allowed tokens that keep one, which is where rejecting a crossing draw and
// renormalizing without it until one stays within ends. Only a crossing pick draws again, so a
// decode that never reaches the bound draws exactly what the unbounded one does. When no allowed
// token stays within (a clip faster than the bound can follow), the pick stands.
// *logprob_raw: the pick's log-prob under the raw (unmasked, temperature 1) distribution; its
// normalizer log sum exp(logits) is *log_normalizer where given (the sampler computes all rows'
// at once, vectorized), else computed here.
int PickToken(const float* logits, int vocab, const std::vector<int>* allowed_ids, DecodeRow* row,
              const PickOptions& options, double* logprob_raw, const PickBound& bound = {},
              const float* log_normalizer = nullptr);

}  // namespace navidrive::driver
