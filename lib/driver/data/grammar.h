// The Driver's output grammar: exactly 12 pairs "(n, n), (n, n), ..., (n, n)" where a number is
// -?(0|[1-9][0-9]{0,2})\.[0-9]{d} (d = 2 for waypoints; 2 then 3 for (a, kappa) actions), then
// </s>: no leading zeros, which the number-piece tokens could otherwise spell ("0" "16.00").
// A byte-level DFA; the sampler walks every vocabulary token's bytes through it to mask the
// logits, so every finished candidate parses, whatever the weights.
//
// StepBound, below, bounds the values the grammar's numbers may take: no waypoint farther than
// max_step_m from the one before (the first from the ego origin), the car's plausible reach in
// one 0.5 s step. It is what driver-sft predict decodes under and what train checks the truth of
// the training clips against.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "driver/data/dataset.h"
#include "driver/data/tokenizer.h"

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
std::optional<std::array<double, kTargetValues>> ParsePairs(std::string_view text, int decimals_first = 2,
                                                 int decimals_second = 2);

// The step bound over the grammar's 24 numbers, read as they are written.
//   waypoints: waypoint i within max_step_m of waypoint i - 1 (of the origin for i = 0): x within
//     px +- B, then y within py +- sqrt(B^2 - (x - px)^2).
//   actions (a, kappa), driven from the clip's speed v by the unicycle model (action/kinematics.h):
//     a step's displacement is at most dt / 2 (|v| + |v'|) with v' = v + a dt, whatever its kappa
//     (the trapezoid of the speeds), so a is held to |v'| <= 2 B / dt - |v| and kappa is free.
//     A clip faster than 2 B / dt cannot keep its first step within B: then nothing the grammar
//     allows is within, and the decode's draws stand (StepBound::Reachable says so up front).
// Values are exact: a number is its integer count of 0.01 (0.001 for kappa) units.
class StepBound {
 public:
  StepBound(double max_step_m, Target target);
  double max_step_m() const { return max_step_m_; }

  // Where one decoded row stands: the number being written (its digits so far) and what the
  // next numbers are bounded by. Plain data: copied to try a token.
  struct Row {
    int number = 0;  // 0..23 (x0, y0, x1, ...; or a0, kappa0, ...); 24 when all are written
    bool negative = false, point = false;
    int int_digits = 0, dec_digits = 0;
    int64_t int_value = 0, dec_value = 0;
    int64_t prev_x = 0, prev_y = 0, x = 0;  // waypoints, in 0.01 m: the waypoint before, this one's x
    double speed_mps = 0;                   // actions: the speed at the start of this step
  };
  Row Start(double speed_mps) const;
  // Feeds grammar-conforming bytes to *row; false when no completion of the numbers written so far
  // stays within the bound (*row is advanced all the same).
  bool Feed(std::string_view bytes, Row* row) const;
  // Whether a clip at this speed can keep its first step within the bound (actions; waypoints
  // always can).
  bool Reachable(double speed_mps) const;

  // A whole candidate (its values on the text's grid) with every step brought within the bound:
  // a waypoint too far is moved onto the circle of B around the (moved) one before, its offset
  // rounded toward it; an acceleration is clamped to what the speed allows. Unchanged when
  // within.
  std::array<double, kTargetValues> Clamp(const std::array<double, kTargetValues>& pairs, double speed_mps) const;

 private:
  int Decimals(int number) const;
  // The values (in units) number `r.number` may take: [lo, hi], empty when lo > hi.
  std::pair<int64_t, int64_t> Interval(const Row& r) const;
  bool Complete(Row* r) const;  // the number just written: within? then what it bounds next

  double max_step_m_;
  Target target_;
};

// The longest step of 12 waypoints (x, y at xy[stride * i], xy[stride * i + 1]), the first from
// the origin.
double LargestStepM(const double* xy, int stride);

// The truth of training clips against a bound: how many take a longer step, and the longest.
struct TruthSteps {
  int64_t clips = 0;
  int64_t over = 0;
  double largest_m = 0;
  std::string largest_token;
};
TruthSteps CountTruthSteps(const std::vector<Example>& examples, double max_step_m);
// The warning train gives when more than 1 % of the clips' truth exceeds the bound; "" otherwise.
std::string TruthStepsWarning(const TruthSteps& steps, double max_step_m);

}  // namespace navidrive::driver
