// The one random generator of navidrive: splitmix64 and the few distributions the code draws
// from, written here rather than taken from <random>, whose distributions (and std::shuffle) are
// the standard library's own, so that a seed gives the same shards, splits, training order and
// samples with every compiler and library.
#pragma once

#include <cstdint>
#include <span>
#include <utility>

namespace navidrive {

class Rng {
 public:
  // `state` is used as given; seeds that differ in a few bits (seed + row) should go through Mix.
  explicit Rng(uint64_t state = 0) : state_(state) {}
  void Seed(uint64_t state) { state_ = state; }

  // splitmix64's finalizer: a bijection that spreads every input bit over the output.
  static uint64_t Mix(uint64_t x) {
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
  }

  uint64_t Next() { return Mix(state_ += 0x9E3779B97F4A7C15ull); }

  // Uniform in [0, n) for n >= 1: the high word of Next() * n (Lemire's multiply-shift; its bias,
  // under n / 2^64, is far below anything a run could see).
  uint64_t Below(uint64_t n) {
    __extension__ using U128 = unsigned __int128;  // GCC / Clang; __extension__ keeps -Wpedantic quiet
    return static_cast<uint64_t>((static_cast<U128>(Next()) * n) >> 64);
  }

  // Uniform in [0, 1): the top 53 bits of Next(), so every value is a double exactly.
  double Uniform01() { return static_cast<double>(Next() >> 11) * (1.0 / 9007199254740992.0); }
  // Uniform in [lo, hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform01(); }
  // Uniform in [lo, hi] by the remainder of Next() (the synthetic scenes' draw; bias ~ range / 2^64).
  int Int(int lo, int hi) { return lo + static_cast<int>(Next() % static_cast<uint64_t>(hi - lo + 1)); }
  bool Chance(double p) { return Uniform01() < p; }

  // Fisher-Yates from the back: every order equally likely.
  template <typename T>
  void Shuffle(std::span<T> values) {
    for (size_t i = values.size(); i > 1; --i) std::swap(values[i - 1], values[Below(i)]);
  }

 private:
  uint64_t state_;
};

}  // namespace navidrive
