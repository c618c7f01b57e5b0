// Internal to lib/driver (includes libtorch): the Driver's torch modules — the transformer LM with
// its image and ego encoders, and the ego-MLP baseline.
#pragma once

#include <string>
#include <vector>

#include "driver/data/dataset.h"
#include "driver/data/model_config.h"
#include "driver/model/fast_step.h"
#include "util/status.h"

#include <torch/torch.h>

namespace navidrive::driver {

// Keys / values of the positions decoded so far. With capacity > 0 the first forward allocates
// [B, H, capacity, head_dim] once and later steps write in place (no per-step reallocation of
// the whole cache); with capacity 0 it grows by concatenation.
struct LayerCache {
  torch::Tensor k, v;
  int64_t len = 0;
  int64_t capacity = 0;
};

// A small CNN over [B, 3, H, W] images -> [B, kVisualTokens, d_model].
struct ImageEncoderImpl : torch::nn::Module {
  ImageEncoderImpl(const ModelConfig& c);
  torch::Tensor forward(const torch::Tensor& images);
  torch::nn::Conv2d c1{nullptr}, c2{nullptr}, c3{nullptr}, c4{nullptr};
};
TORCH_MODULE(ImageEncoder);

// Normalized numeric ego inputs [B, kNumEgoFeatures] -> [B, ego_tokens, d_model]. The
// normalization (training-set mean / std) is a buffer, saved with the weights; normalized values
// are clamped to +-10 (the ego-MLP's too).
struct EgoEncoderImpl : torch::nn::Module {
  EgoEncoderImpl(const ModelConfig& c);
  torch::Tensor forward(const torch::Tensor& features);
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};
  torch::Tensor in_mean, in_std;
  int tokens, d_model;
};
TORCH_MODULE(EgoEncoder);

// What fills the prefix slots of a batch: is_visual / is_ego [B, T] bool mark the slots, images
// [B, 3, H, W] and ego [B, kNumEgoFeatures] their inputs (any of them undefined: no such slots).
struct Prefix {
  torch::Tensor is_visual, images, is_ego, ego;
};

struct BlockImpl : torch::nn::Module {
  BlockImpl(const ModelConfig& c);
  // x [B, T, D]; mask [B, 1, T, Tk] (true = may attend); cache: keys / values so far (updated).
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& mask, LayerCache* cache);
  // The same block by the fast step (fast_step.h) over left-padded rows: pad[b] of row b.
  torch::Tensor ForwardFast(const torch::Tensor& x, const std::vector<int64_t>& pad, Products p);
  // h + the feed-forward of ln2(h), by the fast step.
  torch::Tensor FeedForwardFast(const torch::Tensor& h, Products p);
  // ForwardFast's outputs at the flat positions `index` of [B * T] only ([n, D]), which lie in
  // the rows' query windows (row b's real positions from first[b] on): the keys and values of
  // every position, everything else at the window's queries.
  torch::Tensor ForwardFastAt(const torch::Tensor& x, const std::vector<int64_t>& pad,
                              const std::vector<int64_t>& first, const torch::Tensor& index, Products p);
  torch::nn::LayerNorm ln1{nullptr}, ln2{nullptr};
  torch::nn::Linear qkv{nullptr}, proj{nullptr}, fc1{nullptr}, fc2{nullptr};
  int n_heads;
};
TORCH_MODULE(Block);

// c [M, N] = a [M, K] * w [N, K]^T + beta * c (contiguous float on the CPU): by CpuGemmNT
// (cpu_gemm.h, oneDNN's kernels for this CPU) where it is there, else torch's addmm_.
void ProductInto(const torch::Tensor& a, const torch::Tensor& w, float beta, const torch::Tensor& c);

// Decoder-only pre-norm transformer; the output head is tied to the token embedding.
struct DriverLMImpl : torch::nn::Module {
  DriverLMImpl(const ModelConfig& c);
  // ids [B, T]; pos [B, T]; key_valid [B, Tk] (Tk = cached + T); prefix: the slots the image and
  // ego encoders fill (empty during incremental decoding). Returns hidden states [B, T, D] after
  // the final norm.
  torch::Tensor Hidden(const torch::Tensor& ids, const torch::Tensor& pos, const torch::Tensor& key_valid,
                       const Prefix& prefix, std::vector<LayerCache>* cache);
  // Hidden's rows at the flat positions `index` of [B * T] ([n, D]; no cache), which lie in row
  // b's positions from its real position first[b] on (counted from its first real position). The
  // fast step runs the last block at those windows' queries only: nothing else reaches the head.
  torch::Tensor HiddenAt(const torch::Tensor& ids, const torch::Tensor& pos, const torch::Tensor& key_valid,
                         const Prefix& prefix, const torch::Tensor& index, const std::vector<int64_t>& first);
  torch::Tensor Logits(const torch::Tensor& hidden);
  ModelConfig config;
  // Training's forward and backward by the fast step's functions (fast_step.h) where they apply;
  // off: torch's autograd over the same modules (train --step reference, and all of inference).
  bool fast_step = false;
  Products products = Products::kFloat;  // the fast step's linear layers (fast_step.h)
  // The token, prefix-slot and position embeddings of a batch [B, T, D].
  torch::Tensor Embed(const torch::Tensor& ids, const torch::Tensor& pos, const Prefix& prefix);
  // The rows' left padding when the fast step applies to ids [B, T] with keys key_valid [B, T]
  // (no cache), else empty.
  std::vector<int64_t> FastPadding(const torch::Tensor& ids, const torch::Tensor& key_valid) const;
  torch::nn::Embedding tok_emb{nullptr}, pos_emb{nullptr};
  std::vector<Block> blocks;
  torch::nn::LayerNorm ln_f{nullptr};
  ImageEncoder image_encoder{nullptr};
  EgoEncoder ego_encoder{nullptr};
};
TORCH_MODULE(DriverLM);

// Ego-MLP baseline: normalized ego features -> 12 (x, y) waypoints.
struct EgoMlpImpl : torch::nn::Module {
  EgoMlpImpl(const ModelConfig& c);
  torch::Tensor forward(const torch::Tensor& features);  // raw features -> raw waypoints [B, 24]
  torch::nn::Sequential net{nullptr};
  torch::Tensor in_mean, in_std, out_scale;
};
TORCH_MODULE(EgoMlp);

int64_t CountParameters(torch::nn::Module& m);

}  // namespace navidrive::driver
