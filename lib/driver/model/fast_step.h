// Internal to lib/driver (includes libtorch): the training step's fast path, autograd functions
// whose forward and backward are written out over oneDNN products (kernels/cpu_gemm.h,
// kernels/train_attention.h) instead of torch's products through the system BLAS: the linear
// layers and the causal attention over each row's real positions. The model's modules call them
// when the model's `fast_step` is on (train --step fast, the default) and FastStepApplies; the
// reference path (--step reference) is torch's autograd over the same modules, and the tests
// compare the two's losses and gradients.
#pragma once

#include <vector>

#include <torch/torch.h>

namespace navidrive::driver {

// Whether the fast path can run on x: float on the CPU, oneDNN's product there (with gradients
// on or off: training's validation loss takes it too).
bool FastStepApplies(const torch::Tensor& x);

// The linear layers' products: float, or bfloat16 operands with float accumulation (the float
// weights and gradients stay the optimizer's; train --precision).
enum class Products { kFloat, kBf16 };

// y = x w^T + b (b may be undefined), x [..., in], w [out, in]. With bfloat16 products the forward
// keeps x and w as bfloat16 for the backward (half the memory), and the gradient is rounded to
// bfloat16 once for both of the backward's products.
torch::Tensor FastLinear(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b,
                         Products p = Products::kFloat);

// Causal multi-head attention of left-padded rows: qkv [B, T, 3 D] (queries, keys, values of
// n_heads heads), pad[b] the padding positions of row b -> [B, T, D] (pad rows zero). With
// `first` ([B]), only row b's queries from its real position first[b] on are computed (the rows
// before are zero and pass no gradient): the last block's, at the positions that predict targets.
torch::Tensor FastCausalAttention(const torch::Tensor& qkv, const std::vector<int64_t>& pad, int64_t n_heads,
                                  const std::vector<int64_t>& first = {});

// The padding of each row of key_valid [B, T] when every row is left-padded (false* true*);
// empty when some row is not (the caller then takes the reference path).
std::vector<int64_t> LeftPadding(const torch::Tensor& key_valid);

}  // namespace navidrive::driver
