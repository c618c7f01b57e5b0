#include <cmath>

#include "driver/kernels/cpu_gemm.h"
#include "driver/model/fast_step.h"
#include "driver/model/model.h"

namespace navidrive::driver {

namespace nn = torch::nn;

void ProductInto(const torch::Tensor& a, const torch::Tensor& w, float beta, const torch::Tensor& c) {
  if (CpuGemmNT(a.size(0), w.size(0), a.size(1), a.data_ptr<float>(), w.data_ptr<float>(), beta, c.data_ptr<float>())) {
    return;
  }
  c.addmm_(a, w.t(), beta, 1.0);
}

namespace {

// l(x), with the product by ProductInto (twice the BLAS's rate on the decoder's products here)
// when nothing needs its gradient, x is float on the CPU and oneDNN is there; l(x) otherwise
// (training, a GPU).
torch::Tensor Apply(nn::Linear& l, const torch::Tensor& x) {
  if (torch::GradMode::is_enabled() || !x.is_cpu() || x.scalar_type() != torch::kFloat || !HaveCpuGemm()) return l(x);
  const int64_t out = l->weight.size(0), in = l->weight.size(1), M = x.numel() / in;
  auto y = l->bias.expand({M, out}).contiguous();
  ProductInto(x.contiguous().view({M, in}), l->weight, 1.0f, y);
  std::vector<int64_t> shape = x.sizes().vec();
  shape.back() = out;
  return y.view(shape);
}

}  // namespace

ImageEncoderImpl::ImageEncoderImpl(const ModelConfig& c) {
  c1 = register_module("c1", nn::Conv2d(nn::Conv2dOptions(3, 16, 5).stride(2).padding(2)));
  c2 = register_module("c2", nn::Conv2d(nn::Conv2dOptions(16, 32, 3).stride(2).padding(1)));
  c3 = register_module("c3", nn::Conv2d(nn::Conv2dOptions(32, 64, 3).stride(2).padding(1)));
  c4 = register_module("c4", nn::Conv2d(nn::Conv2dOptions(64, c.d_model, 3).stride(2).padding(1)));
}

torch::Tensor ImageEncoderImpl::forward(const torch::Tensor& images) {
  auto x = torch::relu(c1(images));
  x = torch::relu(c2(x));
  x = torch::relu(c3(x));
  x = c4(x);
  x = torch::adaptive_avg_pool2d(x, {kVisualGridH, kVisualGridW});  // [B, D, 2, 4]
  return x.flatten(2).transpose(1, 2);                             // [B, kVisualTokens, D]
}

namespace {

// Normalized ego inputs are clamped to +-kEgoClampSigma: a heading flip in the pose fallback
// (a yaw rate of -7.5 rad/s, 88 sigma, seen in the traj-train hold-out) would otherwise drive the
// encoders far outside anything trained (no traj-train training window exceeds 10 sigma).
constexpr double kEgoClampSigma = 10.0;

torch::Tensor NormalizeEgo(const torch::Tensor& features, const torch::Tensor& mean, const torch::Tensor& std) {
  return ((features - mean) / std).clamp(-kEgoClampSigma, kEgoClampSigma);
}

}  // namespace

EgoEncoderImpl::EgoEncoderImpl(const ModelConfig& c) : tokens(c.ego_tokens), d_model(c.d_model) {
  fc1 = register_module("fc1", nn::Linear(kNumEgoFeatures, c.d_model));
  fc2 = register_module("fc2", nn::Linear(c.d_model, c.ego_tokens * c.d_model));
  in_mean = register_buffer("in_mean", torch::zeros({kNumEgoFeatures}));
  in_std = register_buffer("in_std", torch::ones({kNumEgoFeatures}));
}

torch::Tensor EgoEncoderImpl::forward(const torch::Tensor& features) {
  auto x = torch::gelu(fc1(NormalizeEgo(features, in_mean, in_std)));
  return fc2(x).view({features.size(0), tokens, d_model});
}

BlockImpl::BlockImpl(const ModelConfig& c) : n_heads(c.n_heads) {
  ln1 = register_module("ln1", nn::LayerNorm(nn::LayerNormOptions({c.d_model})));
  ln2 = register_module("ln2", nn::LayerNorm(nn::LayerNormOptions({c.d_model})));
  qkv = register_module("qkv", nn::Linear(c.d_model, 3 * c.d_model));
  proj = register_module("proj", nn::Linear(c.d_model, c.d_model));
  fc1 = register_module("fc1", nn::Linear(c.d_model, c.d_ff));
  fc2 = register_module("fc2", nn::Linear(c.d_ff, c.d_model));
}

torch::Tensor BlockImpl::forward(const torch::Tensor& x, const torch::Tensor& mask, LayerCache* cache) {
  const int64_t B = x.size(0), T = x.size(1), D = x.size(2), hd = D / n_heads;
  auto qkv_out = Apply(qkv, ln1(x)).view({B, T, 3, n_heads, hd}).permute({2, 0, 3, 1, 4});  // [3, B, H, T, hd]
  auto q = qkv_out[0], k = qkv_out[1], v = qkv_out[2];
  if (cache != nullptr && cache->capacity > 0) {
    if (!cache->k.defined()) {
      cache->k = torch::empty({B, n_heads, cache->capacity, hd}, k.options());
      cache->v = torch::empty({B, n_heads, cache->capacity, hd}, v.options());
      cache->len = 0;
    }
    TORCH_CHECK(cache->len + T <= cache->capacity, "KV cache of ", cache->capacity, " positions overflows");
    cache->k.narrow(2, cache->len, T).copy_(k);
    cache->v.narrow(2, cache->len, T).copy_(v);
    cache->len += T;
    k = cache->k.narrow(2, 0, cache->len);
    v = cache->v.narrow(2, 0, cache->len);
  } else if (cache != nullptr) {
    if (cache->k.defined()) {
      k = torch::cat({cache->k, k}, 2);
      v = torch::cat({cache->v, v}, 2);
    }
    cache->k = k;
    cache->v = v;
    cache->len = k.size(2);
  }
  auto att = torch::matmul(q, k.transpose(-2, -1)) * (1.0 / std::sqrt(static_cast<double>(hd)));
  // -1e9, not -inf: a left-pad query that may attend to nothing gets a uniform (ignored) row
  // instead of NaN.
  att = att.masked_fill(mask.logical_not(), -1e9);
  att = torch::softmax(att, -1);
  auto y = torch::matmul(att, v).transpose(1, 2).reshape({B, T, D});
  auto h = x + Apply(proj, y);
  return h + Apply(fc2, torch::gelu(Apply(fc1, ln2(h))));
}

torch::Tensor BlockImpl::ForwardFast(const torch::Tensor& x, const std::vector<int64_t>& pad, Products p) {
  auto y = FastCausalAttention(FastLinear(ln1(x), qkv->weight, qkv->bias, p), pad, n_heads);
  return FeedForwardFast(x + FastLinear(y, proj->weight, proj->bias, p), p);
}

torch::Tensor BlockImpl::FeedForwardFast(const torch::Tensor& h, Products p) {
  return h + FastLinear(torch::gelu(FastLinear(ln2(h), fc1->weight, fc1->bias, p)), fc2->weight, fc2->bias, p);
}

torch::Tensor BlockImpl::ForwardFastAt(const torch::Tensor& x, const std::vector<int64_t>& pad,
                                       const std::vector<int64_t>& first, const torch::Tensor& index, Products p) {
  const int64_t D = x.size(2);
  auto y = FastCausalAttention(FastLinear(ln1(x), qkv->weight, qkv->bias, p), pad, n_heads, first);
  auto at = [&](const torch::Tensor& t) { return t.reshape({-1, D}).index_select(0, index); };
  return FeedForwardFast(at(x) + FastLinear(at(y), proj->weight, proj->bias, p), p);
}

DriverLMImpl::DriverLMImpl(const ModelConfig& c) : config(c) {
  tok_emb = register_module("tok_emb", nn::Embedding(c.vocab_size, c.d_model));
  pos_emb = register_module("pos_emb", nn::Embedding(c.context, c.d_model));
  for (int i = 0; i < c.n_layers; ++i) blocks.push_back(register_module("block" + std::to_string(i), Block(c)));
  ln_f = register_module("ln_f", nn::LayerNorm(nn::LayerNormOptions({c.d_model})));
  if (c.image) image_encoder = register_module("image_encoder", ImageEncoder(c));
  if (c.ego_tokens > 0) ego_encoder = register_module("ego_encoder", EgoEncoder(c));
  // GPT-2 initialization: N(0, 0.02), residual projections scaled by 1/sqrt(2 L).
  torch::NoGradGuard guard;
  for (auto& p : named_parameters()) {
    const std::string& name = p.key();
    if (name.find("image_encoder") != std::string::npos || name.find("ego_encoder") != std::string::npos) continue;
    if (name.find("ln") != std::string::npos) continue;
    if (name.size() >= 4 && name.compare(name.size() - 4, 4, "bias") == 0) {
      p.value().zero_();
    } else if (name.find("proj.weight") != std::string::npos || name.find("fc2.weight") != std::string::npos) {
      p.value().normal_(0, 0.02 / std::sqrt(2.0 * c.n_layers));
    } else {
      p.value().normal_(0, 0.02);
    }
  }
}

torch::Tensor DriverLMImpl::Embed(const torch::Tensor& ids, const torch::Tensor& pos, const Prefix& prefix) {
  auto x = tok_emb(ids);
  if (config.image && prefix.images.defined() && prefix.is_visual.defined()) {
    auto vis = image_encoder(prefix.images);  // [B, V, D], fills the is_visual slots row by row
    x = x.masked_scatter(prefix.is_visual.unsqueeze(-1).expand_as(x), vis.to(x.dtype()));
  }
  if (config.ego_tokens > 0 && prefix.ego.defined() && prefix.is_ego.defined()) {
    auto ego = ego_encoder(prefix.ego);  // [B, E, D], fills the is_ego slots row by row
    x = x.masked_scatter(prefix.is_ego.unsqueeze(-1).expand_as(x), ego.to(x.dtype()));
  }
  return x + pos_emb(pos);
}

std::vector<int64_t> DriverLMImpl::FastPadding(const torch::Tensor& ids, const torch::Tensor& key_valid) const {
  if (!fast_step || key_valid.size(1) != ids.size(1) || !FastStepApplies(tok_emb->weight)) return {};
  return LeftPadding(key_valid);
}

torch::Tensor DriverLMImpl::Hidden(const torch::Tensor& ids, const torch::Tensor& pos, const torch::Tensor& key_valid,
                                   const Prefix& prefix, std::vector<LayerCache>* cache) {
  const int64_t T = ids.size(1), Tk = key_valid.size(1), past = Tk - T;
  auto x = Embed(ids, pos, prefix);
  if (cache == nullptr) {
    const std::vector<int64_t> pad = FastPadding(ids, key_valid);
    if (!pad.empty()) {
      for (auto& block : blocks) x = block->ForwardFast(x, pad, products);
      return ln_f(x);
    }
  }
  auto opts = torch::TensorOptions().device(ids.device());
  auto qi = torch::arange(past, past + T, opts.dtype(torch::kLong)).unsqueeze(1);
  auto ki = torch::arange(0, Tk, opts.dtype(torch::kLong)).unsqueeze(0);
  auto mask = (ki <= qi).unsqueeze(0).unsqueeze(0) & key_valid.unsqueeze(1).unsqueeze(1);  // [B, 1, T, Tk]
  if (cache != nullptr && cache->size() != blocks.size()) cache->resize(blocks.size());
  for (size_t i = 0; i < blocks.size(); ++i) x = blocks[i]->forward(x, mask, cache ? &(*cache)[i] : nullptr);
  return ln_f(x);
}

torch::Tensor DriverLMImpl::HiddenAt(const torch::Tensor& ids, const torch::Tensor& pos, const torch::Tensor& key_valid,
                                     const Prefix& prefix, const torch::Tensor& index,
                                     const std::vector<int64_t>& first) {
  const std::vector<int64_t> pad = FastPadding(ids, key_valid);
  if (pad.empty() || first.size() != pad.size() || blocks.empty()) {
    auto h = Hidden(ids, pos, key_valid, prefix, nullptr);
    return h.reshape({-1, h.size(2)}).index_select(0, index);
  }
  auto x = Embed(ids, pos, prefix);
  for (size_t i = 0; i + 1 < blocks.size(); ++i) x = blocks[i]->ForwardFast(x, pad, products);
  return ln_f(blocks.back()->ForwardFastAt(x, pad, first, index, products));
}

torch::Tensor DriverLMImpl::Logits(const torch::Tensor& hidden) {
  if (fast_step && FastStepApplies(hidden)) return FastLinear(hidden, tok_emb->weight, torch::Tensor(), products);
  return torch::matmul(hidden, tok_emb->weight.t());
}

EgoMlpImpl::EgoMlpImpl(const ModelConfig& c) {
  net = register_module("net", nn::Sequential());
  int in = kNumEgoFeatures;
  for (int i = 0; i < c.mlp_layers - 1; ++i) {
    net->push_back(nn::Linear(in, c.mlp_hidden));
    net->push_back(nn::GELU());
    in = c.mlp_hidden;
  }
  net->push_back(nn::Linear(in, 2 * kNumFuture));
  in_mean = register_buffer("in_mean", torch::zeros({kNumEgoFeatures}));
  in_std = register_buffer("in_std", torch::ones({kNumEgoFeatures}));
  out_scale = register_buffer("out_scale", torch::ones({2 * kNumFuture}));
}

torch::Tensor EgoMlpImpl::forward(const torch::Tensor& features) {
  return net->forward(NormalizeEgo(features, in_mean, in_std)) * out_scale;
}

int64_t CountParameters(torch::nn::Module& m) {
  int64_t n = 0;
  for (const auto& p : m.parameters()) n += p.numel();
  return n;
}

}  // namespace navidrive::driver
