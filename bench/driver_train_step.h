// Measurements for bench/driver_bench.cc, through the same libtorch / BLAS and model code that
// driver-sft uses.
#pragma once

#include "driver/data/model_config.h"
#include "driver/model/fast_step.h"
#include "util/status.h"

namespace navidrive::driver {

// This machine's fp32 matmul rate (GFLOP/s): n x n times n x n, best of `reps` after one
// warm-up, the faster of torch's product and oneDNN's. The denominator of model-FLOPs utilization.
Result<double> MeasureMatmulGflops(int n, int reps, int threads);
// The same for oneDNN's bfloat16 product (float accumulation), the peak of --precision bf16.
Result<double> MeasureBf16MatmulGflops(int n, int reps, int threads);

// The training step alone on a fixed random batch (batch x seq_len tokens, the last target_len
// supervised), for the side-by-side with PyTorch (bench/driver_bench_pytorch.py builds the same
// model). Returns tokens/s over `steps` steps after one warm-up step. fast: train --step fast
// (model/fast_step.h) with `products` as its linear layers' (--precision), else --step reference.
Result<double> BenchmarkTrainStep(const ModelConfig& model, int batch, int seq_len, int target_len, int steps,
                                  int threads, bool fast = true, Products products = Products::kFloat);

}  // namespace navidrive::driver
