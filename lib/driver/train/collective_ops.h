// Internal to lib/driver (includes libtorch): what the trainers exchange between ranks (see
// collective.h). Every call is a no-op at world size 1; a failure (a rank that died, or one that
// hung past --dist-timeout) is an error saying so, never a hang.
#pragma once

#include <cstdint>
#include <vector>

#include "driver/train/collective.h"

#include <torch/torch.h>

namespace navidrive::driver {

// Gradients are summed in buckets of about this many bytes (one flattened buffer each).
inline constexpr int64_t kGradientBucketBytes = 25 << 20;

// Sums the gradients of `params` over the ranks, in place. Each rank's loss is its part of the
// step's NLL divided by the whole step's target tokens, so the sum is the gradient of the mean
// over the global batch: what one process computes, the average the ranks agree on.
Status SumGradients(Collective& ranks, const std::vector<torch::Tensor>& params,
                    int64_t bucket_bytes = kGradientBucketBytes);
// Sums `values` (any dtype Gloo takes; float64 for losses and counts) over the ranks, in place.
Status SumOverRanks(Collective& ranks, torch::Tensor& values);
// Rank 0's parameters and buffers replace every other rank's.
Status BroadcastModule(Collective& ranks, torch::nn::Module& module);
// Seconds spent in SumGradients so far (the benchmark's all-reduce time).
double GradientSumSeconds(const Collective& ranks);

}  // namespace navidrive::driver
