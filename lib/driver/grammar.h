// The Driver's output grammar: exactly 12 pairs "(n, n), (n, n), ..., (n, n)" where a number is
// -?(0|[1-9][0-9]{0,2})\.[0-9]{d} (d = 2 for waypoints; 2 then 3 for (a, kappa) actions), then
// </s>: no leading zeros, which the number-piece tokens could otherwise spell ("0" "16.00").
// A byte-level DFA; the sampler walks every vocabulary token's bytes through it to mask the
// logits, so every finished candidate parses, whatever the weights.
#pragma once

#include <array>
#include <optional>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "driver/tokenizer.h"

namespace navidrive::driver {

class OutputGrammar {
 public:
  static constexpr int kReject = -1;
  OutputGrammar(int decimals_first, int decimals_second);
  int Start() const { return 0; }
  int Step(int state, unsigned char c) const;
  int StepString(int state, std::string_view s) const;
  bool IsFinal(int state) const;
  // Longest accepted string in bytes (an upper bound on the tokens of a candidate).
  int MaxBytes() const;
  // For every token id: the state after it, or kReject. </s> maps to the state itself when the
  // state is final and to kReject otherwise; other specials are always rejected. Cached per state.
  const std::vector<int>& TokenTransitions(int state, const Tokenizer& tokenizer);
  // The ids TokenTransitions does not reject, ascending (the sampler's candidate list). Cached
  // per state: once a state is cached, lookups of it may run concurrently.
  const std::vector<int>& AllowedIds(int state, const Tokenizer& tokenizer);

 private:
  int d0_, d1_;
  std::unordered_map<int, std::vector<int>> cache_;
  std::unordered_map<int, std::vector<int>> ids_cache_;
};

// Parses the 12 pairs of a grammar-conforming text (x1, y1, ..., x12, y12); nullopt otherwise.
std::optional<std::array<double, 24>> ParsePairs(std::string_view text, int decimals_first = 2,
                                                 int decimals_second = 2);

}  // namespace navidrive::driver
