// eval-l2 scoring throughput: N clips x K = 6 candidates x 12 waypoints, min-of-K by ADE (the
// paper's rule), per-clip metrics and the summary. Target: 1 M predictions x K = 6 in under 2 s.
//   ninja -C build eval_bench && build/bin/eval_bench --benchmark_filter=ScoreMinAde
#include <vector>

#include <benchmark/benchmark.h>

#include "eval/bootstrap.h"
#include "eval/metrics.h"

namespace {

using namespace navidrive::eval;

struct Data {
  std::vector<double> gt, cand;
};

const Data& MakeData(int64_t n, int k) {
  static Data d;
  if (static_cast<int64_t>(d.gt.size()) == n * kValuesPerCandidate) return d;
  d.gt.resize(n * kValuesPerCandidate);
  d.cand.resize(n * k * kValuesPerCandidate);
  navidrive::Rng rng = BootstrapRng(42);
  auto u = [&]() { return rng.Uniform01(); };
  for (int64_t r = 0; r < n; ++r) {
    const double v = 10 * u();
    for (int i = 0; i < kNumFuture; ++i) {
      d.gt[r * 24 + 2 * i] = v * 0.5 * (i + 1);
      d.gt[r * 24 + 2 * i + 1] = 0.1 * i * (u() - 0.5);
      for (int c = 0; c < k; ++c) {
        d.cand[(r * k + c) * 24 + 2 * i] = d.gt[r * 24 + 2 * i] + (u() - 0.5) * (i + 1) * 0.3;
        d.cand[(r * k + c) * 24 + 2 * i + 1] = d.gt[r * 24 + 2 * i + 1] + (u() - 0.5) * (i + 1) * 0.2;
      }
    }
  }
  return d;
}

void ScoreMinAde(benchmark::State& state) {
  const int64_t n = state.range(0);
  constexpr int k = 6;
  const Data& d = MakeData(n, k);
  std::vector<ClipScore> scores(n);
  std::vector<MetricRow> rows(n);
  for (auto _ : state) {
    ScoreClips(d.gt.data(), d.cand.data(), n, k, Selection::kMinAde, scores.data());
    for (int64_t i = 0; i < n; ++i) rows[i] = PerClipMetrics(scores[i], 2.0);
    const Summary s = Summarize(rows);
    benchmark::DoNotOptimize(s.mean[kAtTimeAvg]);
  }
  state.SetItemsProcessed(state.iterations() * n);
  state.counters["candidates"] = static_cast<double>(n * k);
}
BENCHMARK(ScoreMinAde)->Arg(1'000'000)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
