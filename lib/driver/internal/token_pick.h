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
};

// Picks the next token from raw logits [vocab]: specials other than </s> and, when `allowed` is
// given, the tokens the grammar rejects (allowed[id] < 0) are out; then the row's greedy choice,
// or nucleus sampling at the temperature from the row's RNG. *logprob_raw: the pick's log-prob
// under the raw (unmasked, temperature 1) distribution.
int PickToken(const float* logits, int vocab, const std::vector<int>* allowed, DecodeRow* row,
              const PickOptions& options, double* logprob_raw);

}  // namespace navidrive::driver
