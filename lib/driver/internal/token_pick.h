// Internal to lib/driver: the sampler's per-step choice for one decoded row — from that row's
// raw logits to the next token — apart from the model step that produces the logits (sampler.h).
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace navidrive::driver {

// The state of one decoded row (a candidate being written).
struct DecodeRow {
  std::vector<int> ids;  // generated tokens, </s> not included
  int state = 0;         // output-grammar state after ids
  bool done = false;     // </s> picked
  double logprob = 0;    // sum of the raw model log-probs of the picked tokens
  std::mt19937_64 rng;
  bool greedy = false;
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

// Picks the next token from raw logits [vocab]: specials other than </s> are out and, when
// `allowed_ids` is given, every token but those (ascending ids, OutputGrammar::AllowedIds); then
// the row's greedy choice, or nucleus sampling at the temperature from the row's RNG.
// *logprob_raw: the pick's log-prob under the raw (unmasked, temperature 1) distribution.
int PickToken(const float* logits, int vocab, const std::vector<int>* allowed_ids, DecodeRow* row,
              const PickOptions& options, double* logprob_raw);

}  // namespace navidrive::driver
