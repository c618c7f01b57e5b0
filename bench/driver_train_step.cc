#include "driver_train_step.h"

#include <algorithm>
#include <chrono>
#include <optional>
#include <random>

#include "driver/kernels/cpu_gemm.h"
#include "driver/model/runtime.h"
#include "driver/model/batch.h"
#include "driver/model/lm_loss.h"
#include "driver/train/schedule.h"

namespace navidrive::driver {
namespace {

// The fastest of `reps` runs of product() after one warm-up, in seconds; a run that returns false
// fails the measurement.
template <typename Product>
std::optional<double> BestSeconds(int reps, Product product) {
  product();
  double best = 1e30;
  for (int i = 0; i < reps; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    if (!product()) return std::nullopt;
    best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  return best;
}

double GflopsOfProduct(int n, double seconds) { return 2.0 * n * n * static_cast<double>(n) / seconds / 1e9; }

}  // namespace

Result<double> MeasureMatmulGflops(int n, int reps, int threads) {
  if (n < 16 || reps < 1) return Status::InvalidArgument("need n >= 16 and reps >= 1");
  if (threads > 0) {
    torch::set_num_threads(threads);
    SetBlasThreads(threads);
  }
  torch::manual_seed(0);
  auto a = torch::randn({n, n}), b = torch::randn({n, n}), c = torch::empty({n, n});
  // the faster of torch's product (the system BLAS) and oneDNN's (the fast step's), on `threads`
  double best = *BestSeconds(reps, [&] {
    torch::matmul_out(c, a, b);
    return true;
  });
  if (HaveCpuGemm()) {
    const Gemm g{false, false, n, n, n, 1.0f, a.data_ptr<float>(), n, b.data_ptr<float>(), n, 0.0f, c.data_ptr<float>(), n,
                 std::max(1, threads > 0 ? threads : torch::get_num_threads())};
    const auto onednn = BestSeconds(reps, [&] { return CpuGemm(g); });
    if (!onednn) return Status::Internal("oneDNN's float product failed");
    best = std::min(best, *onednn);
  }
  return GflopsOfProduct(n, best);
}

Result<double> MeasureBf16MatmulGflops(int n, int reps, int threads) {
  if (n < 16 || reps < 1) return Status::InvalidArgument("need n >= 16 and reps >= 1");
  if (!HaveCpuGemmBf16()) return Status::Unimplemented("oneDNN's bfloat16 product is not loaded");
  std::vector<uint16_t> a(static_cast<size_t>(n) * n, 0x3f80), b(a.size(), 0x3f80);  // ones
  std::vector<float> c(a.size());
  const GemmBf16 g{false, false, n, n, n, 1.0f, a.data(), n, b.data(), n, 0.0f, c.data(), n, std::max(1, threads)};
  const auto best = BestSeconds(reps, [&] { return CpuGemmBf16(g); });
  if (!best) return Status::Internal("oneDNN's bfloat16 product failed");
  return GflopsOfProduct(n, *best);
}

namespace {

// `batch` rows of seq_len random non-special tokens, the last target_len supervised.
std::vector<Encoded> RandomRows(const ModelConfig& mc, int batch, int seq_len, int target_len) {
  std::mt19937_64 rng(0);
  std::vector<Encoded> rows(batch);
  for (auto& r : rows) {
    for (int j = 0; j < seq_len; ++j) {
      r.ids.push_back(Tokenizer::kNumSpecial + static_cast<int>(rng() % (mc.vocab_size - Tokenizer::kNumSpecial)));
    }
    r.target_begin = seq_len - target_len;
  }
  return rows;
}

}  // namespace

Result<double> BenchmarkTrainStep(const ModelConfig& mc, int batch, int seq_len, int target_len, int steps,
                                  int threads, bool fast, Products products) {
  KeepLargeAllocationsInTheHeap();
  NAVI_RETURN_IF_ERROR(mc.Check());
  if (seq_len > mc.context || target_len >= seq_len || steps < 1) {
    return Status::InvalidArgument("need target_len < seq_len <= context and steps >= 1");
  }
  if (threads > 0) {
    torch::set_num_threads(threads);
    SetBlasThreads(threads);
  }
  torch::manual_seed(0);
  DriverLM model(mc);
  model->fast_step = fast;
  model->products = products;
  auto opt = MakeOptimizer(*model, TrainOptions{});
  const std::vector<Encoded> rows = RandomRows(mc, batch, seq_len, target_len);
  Batch b = MakeBatch(RowPointers(rows), PrefixInputs{}, true);
  auto step = [&]() {
    opt->zero_grad();
    (SumNll(model, b) / static_cast<double>(b.target_tokens)).backward();
    torch::nn::utils::clip_grad_norm_(model->parameters(), 1.0);
    opt->step();
  };
  step();
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < steps; ++i) step();
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return static_cast<double>(steps) * batch * seq_len / s;
}

}  // namespace navidrive::driver
