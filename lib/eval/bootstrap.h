// Seeded bootstrap over clips: percentile 95 % confidence intervals of means, and the paired
// bootstrap test of two models on the same tokens. The resampling uses our own generator
// (util/rng.h), not std:: distributions, so a seed gives the same
// intervals on every platform and standard library.
#pragma once

#include <cstdint>
#include <vector>

#include "util/rng.h"

namespace navidrive::eval {

// The resampling's generator for `seed` (util/rng.h).
inline Rng BootstrapRng(uint64_t seed) { return Rng(seed * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull); }

struct Interval {
  double lo = 0, hi = 0;
};

// `values` is n x m row-major (m metrics per clip); one interval per metric, all from the same
// resamples. n == 0 gives zero intervals.
std::vector<Interval> BootstrapMeanCI(const double* values, int64_t n, int m, int resamples, uint64_t seed,
                                      double level = 0.95);

struct PairedComparison {
  int64_t n = 0;
  double mean_a = 0, mean_b = 0;
  double mean_diff = 0;  // mean of (a - b)
  Interval ci;           // percentile interval of the mean difference
  double p_value = 1;    // two-sided, H0: mean difference 0 (bootstrap of the null-centred differences)
};
PairedComparison PairedBootstrap(const std::vector<double>& a, const std::vector<double>& b, int resamples,
                                 uint64_t seed, double level = 0.95);

}  // namespace navidrive::eval
