// Internal to lib/driver (includes libtorch): the shared-prefix decoder's model step on the CPU
// (sampler.h). The LM's arithmetic (BlockImpl::forward: pre-norm attention and GELU MLP, then
// ln_f and the tied head) over the rows' new tokens, written out over buffers that a lane keeps
// from batch to batch: the products by ProductInto (model.h), the attention by the loops of
// attention_loops.h, the softmax by softmax_rows.h, the layer norms and the embedding sums by
// hand, the GELU by torch into those buffers. Written with torch operators, a step was ~60 of them on 48 x 128
// tensors, each allocating its output; over these buffers predict samples 1.1x faster at --k 6
// and 1.2x at --samples 96.
//
// Rows r = (prompt b, sample s), r = b * S + s, as the sampler's; attention rows n = ((b * H + h)
// * S + s), the layouts of attention_loops.h.
#pragma once

#include <cstdint>
#include <vector>

#include "driver/kernels/attention_loops.h"
#include "driver/model/model.h"

namespace navidrive::driver {

class SharedStep {
 public:
  // S rows per prompt, each generating at most max_new tokens.
  SharedStep(DriverLM model, int64_t S, int64_t max_new);

  // A new batch. cache: the prefill's keys / values per layer ([B, H, T, hd] each); valid
  // [B, T]: which of the prompts' positions are tokens (false: padding).
  void Start(const std::vector<LayerCache>& cache, const torch::Tensor& valid);

  // The rows' next tokens ids[r] at positions pos[r]: the logits [R, V] of the token after them
  // (a view of a buffer, overwritten by the next call).
  torch::Tensor Forward(const std::vector<int64_t>& ids, const std::vector<int64_t>& pos);

 private:
  void Embed(const std::vector<int64_t>& ids, const std::vector<int64_t>& pos);
  void Block(size_t layer);
  // h_ (normalized) -> y_rows_ [R, D], the attention output before the projection.
  void Attention(size_t layer);
  void ToHeadRows(float* q, float* k, float* v) const;
  void MaskPadding(float* scores) const;
  void ToTokenRows(const float* y);

  DriverLM model_;
  int64_t S_, H_, hd_, D_, F_, V_, cap_;
  int64_t B_ = 0, T_ = 0, R_ = 0;  // this batch's
  AttentionLayout layout_;          // G: the keys generated so far
  std::vector<torch::Tensor> prompt_kt_, prompt_v_, gen_kt_, gen_v_;
  std::vector<uint8_t> valid_;  // [B, T]: 0 at the prompts' padding
  bool padded_ = false;
  // [R, D] the residual stream and the normalized input of a sublayer; [R, 3D]; [N, hd] x 4;
  // [R, D]; [N, T + cap] (the scores, then in place their softmax); [R, F]; [R, V]: views of
  // store_, kept from batch to batch, as the per-layer ones of layer_store_.
  torch::Tensor x_, h_, qkv_, q_, k_, v_, y_, y_rows_, scores_, f_, logits_;
  torch::Tensor store_[11];
  std::vector<torch::Tensor> layer_store_;
};

}  // namespace navidrive::driver
