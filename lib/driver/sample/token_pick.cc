#include "driver/sample/token_pick.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <utility>

#include "driver/data/tokenizer.h"
#include "util/hash.h"

namespace navidrive::driver {

uint64_t SeedFor(uint64_t seed, const std::string& token, int k) {
  return Rng::Mix(Hash64(token) ^ (seed * 0x9E3779B97F4A7C15ULL) ^ (static_cast<uint64_t>(k + 1) * 0xBF58476D1CE4E5B9ULL));
}

namespace {

using Scored = std::vector<std::pair<double, int>>;  // (logit, then weight; token id)

// log of the softmax normalizer of the raw logits.
double LogNormalizer(const float* logits, int vocab) {
  float mx = -INFINITY;
  for (int i = 0; i < vocab; ++i) mx = std::max(mx, logits[i]);
  double z = 0;
  for (int i = 0; i < vocab; ++i) z += std::exp(static_cast<double>(logits[i] - mx));
  return mx + std::log(z);
}

bool Special(int i) { return i == Tokenizer::kPad || i == Tokenizer::kBos || i == Tokenizer::kSep; }

Scored AllowedTokens(const float* logits, int vocab, const std::vector<int>* allowed_ids) {
  Scored cand;
  if (allowed_ids != nullptr) {
    cand.reserve(allowed_ids->size());
    for (int i : *allowed_ids) {
      if (!Special(i)) cand.emplace_back(logits[i], i);
    }
  } else {
    for (int i = 0; i < vocab; ++i) {
      if (!Special(i)) cand.emplace_back(logits[i], i);
    }
  }
  if (cand.empty()) cand.emplace_back(logits[Tokenizer::kEos], Tokenizer::kEos);  // unreachable with the grammar
  return cand;
}

// One draw in proportion to the weights, walking them in the order given.
int Draw(const Scored& cand, size_t keep, double kept, Rng* rng) {
  const double u = rng->Uniform(0, kept);
  double acc = 0;
  for (size_t i = 0; i < keep; ++i) {
    acc += cand[i].first;
    if (u < acc) return cand[i].second;
  }
  return cand[keep - 1].second;
}

// Top-p sampling over the tempered weights: the most likely tokens (ties: the lower id) up to
// mass top_p, then one draw in proportion to their weights. With top_p 1 every token is kept,
// and the draw walks them in the grammar's order: the same distribution without a sort per row
// and step (the sort was a tenth of predict's time at --top-p 1).
int SampleNucleus(Scored cand, const PickOptions& o, Rng* rng) {
  double cmx = -INFINITY;
  for (auto& [l, i] : cand) cmx = std::max(cmx, l);
  double total = 0;
  for (auto& [l, i] : cand) total += (l = std::exp((l - cmx) / o.temperature));
  if (o.top_p >= 1) return Draw(cand, cand.size(), total, rng);
  std::sort(cand.begin(), cand.end(),
            [](const auto& a, const auto& b) { return a.first > b.first || (a.first == b.first && a.second < b.second); });
  double cum = 0;
  size_t keep = 0;
  while (keep < cand.size()) {
    cum += cand[keep].first / total;
    ++keep;
    if (cum >= o.top_p) break;
  }
  double kept = 0;
  for (size_t i = 0; i < keep; ++i) kept += cand[i].first;
  return Draw(cand, keep, kept, rng);
}

int Choose(Scored cand, DecodeRow* row, const PickOptions& options) {
  return row->greedy ? std::max_element(cand.begin(), cand.end())->second
                     : SampleNucleus(std::move(cand), options, &row->rng);
}

// Whether `id` keeps the row within the bound; *next: the row's bound state after it.
bool Within(const PickBound& b, const DecodeRow& row, int id, StepBound::Row* next) {
  *next = row.bound;
  return id == Tokenizer::kEos || b.bound->Feed(b.tokenizer->Piece(id), next);
}

// `pick`, or when it crosses the bound, the choice made again among the tokens that do not.
int KeepWithinBound(int pick, const float* logits, int vocab, const std::vector<int>* allowed_ids, DecodeRow* row,
                    const PickOptions& options, const PickBound& b) {
  StepBound::Row next;
  if (Within(b, *row, pick, &next)) {
    row->bound = next;
    return pick;
  }
  Scored within;
  StepBound::Row tried;
  for (const auto& c : AllowedTokens(logits, vocab, allowed_ids)) {
    if (Within(b, *row, c.second, &tried)) within.push_back(c);
  }
  if (within.empty()) {
    row->bound = next;
    return pick;
  }
  ++row->bound_redraws;
  pick = Choose(std::move(within), row, options);
  Within(b, *row, pick, &row->bound);
  return pick;
}

}  // namespace

int PickToken(const float* logits, int vocab, const std::vector<int>* allowed_ids, DecodeRow* row,
              const PickOptions& options, double* logprob_raw, const PickBound& bound, const float* log_normalizer) {
  int pick = Choose(AllowedTokens(logits, vocab, allowed_ids), row, options);
  if (bound.bound != nullptr) pick = KeepWithinBound(pick, logits, vocab, allowed_ids, row, options, bound);
  *logprob_raw = 0.0;
  if (options.logprob) {
    *logprob_raw = logits[pick] - (log_normalizer != nullptr ? *log_normalizer : LogNormalizer(logits, vocab));
  }
  return pick;
}

}  // namespace navidrive::driver
