// Driver benchmarks: this machine's fp32 matmul peak (BM_MatmulPeak: libtorch's BLAS or oneDNN, the faster)
// and oneDNN's bf16 one (BM_MatmulPeakBf16), the training step's causal attention alone
// (BM_TrainAttention), the training step (tokens/s, and model-FLOPs utilization against the peak
// of its products measured in the same run; NAVIDRIVE_PEAK_GFLOPS / NAVIDRIVE_BF16_PEAK_GFLOPS
// override them), and
// the grammar mask the sampler computes per decoding step, and the two ways predict --samples
// turns one clip's samples into K = 6 candidates (BM_Selection: 0 = clusters, 1 = risk; the
// second argument is the sample count), to set beside the decoding time of those samples. The
// PyTorch side-by-side is
// bench/driver_bench_vs_pytorch.sh.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <random>

#include "driver_train_step.h"
#include "driver/kernels/train_attention.h"
#include "driver/sample/consensus.h"
#include "driver/data/dataset.h"
#include "driver/data/grammar.h"
#include "driver/data/tokenizer.h"

using namespace navidrive::driver;

namespace {

double g_peak_gflops = 0;  // measured by BM_MatmulPeak (registered first, so it runs first)
double g_bf16_peak_gflops = 0;  // by BM_MatmulPeakBf16, the peak of the bf16 step

// Torch intra-op threads for both benchmarks: NAVIDRIVE_THREADS (0 or unset: torch's default).
int Threads() {
  const char* t = std::getenv("NAVIDRIVE_THREADS");
  return t ? std::atoi(t) : 0;
}

// One n^3 product's rate by `measure` (n the benchmark's argument), kept in *peak when higher.
void MeasurePeak(benchmark::State& state, navidrive::Result<double> (*measure)(int, int, int), double* peak) {
  double gflops = 0;
  for (auto _ : state) {
    auto r = measure(static_cast<int>(state.range(0)), 5, Threads());
    if (!r.ok()) {
      state.SkipWithError(r.status().ToString().c_str());
      return;
    }
    gflops = *r;
  }
  *peak = std::max(*peak, gflops);
  state.counters["gflops"] = gflops;
}

void BM_MatmulPeak(benchmark::State& state) { MeasurePeak(state, MeasureMatmulGflops, &g_peak_gflops); }
BENCHMARK(BM_MatmulPeak)->Arg(512)->Arg(1024)->Arg(2048)->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_MatmulPeakBf16(benchmark::State& state) { MeasurePeak(state, MeasureBf16MatmulGflops, &g_bf16_peak_gflops); }
BENCHMARK(BM_MatmulPeakBf16)->Arg(2048)->Unit(benchmark::kMillisecond)->Iterations(1);

// Width, layers, heads, sequence length and the step (0: --step reference, 1: fast with fp32
// products, 2: fast with bf16 products; MFU against the peak of its products) as the benchmark's
// arguments; batches of 16 sequences, the last 47 % of each supervised (298 tokens
// with 140 supervised: the real-scale run's mean sequence; ~600: prompts with reasoning).
void BM_TrainStep(benchmark::State& state) {
  ModelConfig c;
  c.numbers = NumberTokens::kDigits;  // the real-scale run's tokenizer: 416 tokens, numbers digit by digit
  c.vocab_size = 416;
  c.d_model = static_cast<int>(state.range(0));
  c.n_layers = static_cast<int>(state.range(1));
  c.n_heads = static_cast<int>(state.range(2));
  c.d_ff = 4 * c.d_model;
  const int batch = 16, seq = static_cast<int>(state.range(3)), target = seq * 140 / 298;
  c.context = std::max(c.context, seq);
  const bool fast = state.range(4) != 0, bf16 = state.range(4) == 2;
  double tps = 0;
  for (auto _ : state) {
    auto r = BenchmarkTrainStep(c, batch, seq, target, 3, Threads(), fast, bf16 ? Products::kBf16 : Products::kFloat);
    if (!r.ok()) {
      state.SkipWithError(r.status().ToString().c_str());
      return;
    }
    tps = *r;
  }
  const double d = c.d_model, L = c.n_layers;
  // 6 x non-embedding parameters per token, plus the attention score / value products.
  const double flops_per_token = 6.0 * L * 12 * d * d + 6.0 * L * 2 * seq * d + 6.0 * d * c.vocab_size * target / seq;
  const char* peak_env = std::getenv(bf16 ? "NAVIDRIVE_BF16_PEAK_GFLOPS" : "NAVIDRIVE_PEAK_GFLOPS");
  const double measured = bf16 ? g_bf16_peak_gflops : g_peak_gflops;
  const double peak = peak_env ? std::atof(peak_env) : measured > 0 ? measured : 1.0;
  state.counters["tokens_per_s"] = tps;
  state.counters["model_gflops"] = tps * flops_per_token / 1e9;
  state.counters["peak_gflops"] = peak;
  state.counters["mfu"] = tps * flops_per_token / 1e9 / peak;
}
BENCHMARK(BM_TrainStep)
    ->ArgNames({"width", "layers", "heads", "seq", "step"})
    ->ArgsProduct({{128}, {4}, {4}, {298, 600}, {0, 1, 2}})
    ->ArgsProduct({{64}, {2}, {2}, {298}, {0, 1, 2}})
    ->ArgsProduct({{256}, {6}, {8}, {298, 600}, {0, 1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

// The training step's causal attention alone, forward and backward (kernels/train_attention.h),
// over 16 unpadded rows of `seq` tokens, width 128, 4 heads: its share of BM_TrainStep's time.
void BM_TrainAttention(benchmark::State& state) {
  TrainAttentionShape s;
  s.B = 16, s.T = state.range(0), s.D = 128, s.H = 4, s.pad.assign(s.B, 0);
  s.scale = 1.0f / std::sqrt(32.0f);
  std::mt19937 rng(1);
  std::normal_distribution<float> n(0, 1);
  std::vector<float> qkv(s.B * s.T * 3 * s.D), y(s.B * s.T * s.D), dqkv(qkv.size());
  for (auto& v : qkv) v = n(rng);
  for (auto _ : state) {
    if (!CausalAttentionForward(s, qkv.data(), y.data()) || !CausalAttentionBackward(s, qkv.data(), y.data(), dqkv.data())) {
      state.SkipWithError("oneDNN's sgemm is not loaded");
      return;
    }
    benchmark::DoNotOptimize(dqkv.data());
  }
}
BENCHMARK(BM_TrainAttention)->Arg(206)->Arg(600)->Unit(benchmark::kMillisecond);

void BM_GrammarMask(benchmark::State& state) {
  std::vector<std::string> corpus;
  double wp[36];
  for (int i = 0; i < 36; ++i) wp[i] = 0.37 * i - 3;
  for (int i = 0; i < 50; ++i) corpus.push_back(FormatWaypointTarget(wp) + " the road ahead is clear");
  Tokenizer tok = Tokenizer::Train(corpus, 600, NumberTokens::kPieces).value();
  const std::string text = FormatWaypointTarget(wp);
  for (auto _ : state) {
    OutputGrammar g(2, 2);  // cold cache: the first candidate of a predict run
    int s = g.Start();
    for (int id : tok.Encode(text)) s = g.TokenTransitions(s, tok)[id];
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_GrammarMask)->Unit(benchmark::kMillisecond);

// Samples shaped like a Driver's: speeds around 8 m/s with a spread, a few turning, rounded to
// the two decimals the text carries.
void BM_Selection(benchmark::State& state) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> speed(8, 1), curve(0, 0.02);
  std::vector<Pairs> samples(state.range(1));
  for (Pairs& p : samples) {
    const double v = speed(rng), c = curve(rng);
    for (int i = 0; i < 12; ++i) {
      const double t = 0.5 * (i + 1);
      p[2 * i] = std::round(100 * v * t) / 100, p[2 * i + 1] = std::round(100 * c * v * v * t * t / 2) / 100;
    }
  }
  for (auto _ : state) {
    auto c = state.range(0) == 0 ? ConsensusCandidates(samples, 6) : RiskCandidates(samples, 6);
    benchmark::DoNotOptimize(c.data());
  }
}
BENCHMARK(BM_Selection)->Args({0, 48})->Args({1, 48})->Args({0, 96})->Args({1, 96})->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
