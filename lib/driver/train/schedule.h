// Internal to lib/driver (includes libtorch): the optimizer and its learning-rate schedule —
// AdamW (betas 0.9 / 0.95; no weight decay on vectors and the position embedding), linear warmup
// over warmup_frac of the steps, then a cosine down to min_lr_frac of the peak.
#pragma once

#include <cstdint>
#include <memory>

#include "driver/options.h"

#include <torch/torch.h>

namespace navidrive::driver {

// The learning rate of optimizer step `step` of `total`.
double LrAt(const TrainOptions& o, int64_t step, int64_t total);
void SetLr(torch::optim::Optimizer& opt, double lr);
std::unique_ptr<torch::optim::AdamW> MakeOptimizer(torch::nn::Module& m, const TrainOptions& o);

}  // namespace navidrive::driver
