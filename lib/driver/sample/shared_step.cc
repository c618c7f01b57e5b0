#include <cmath>
#include <cstring>
#include <initializer_list>

#include "driver/sample/shared_step.h"

#include "driver/kernels/softmax_rows.h"

#include <ATen/Parallel.h>

namespace navidrive::driver {

namespace {

float* F(const torch::Tensor& t) { return t.data_ptr<float>(); }

// out [R, D] = bias broadcast over the rows, the C of a product with beta 1.
void RowsOf(const torch::Tensor& bias, const torch::Tensor& out) {
  const int64_t R = out.size(0), D = out.size(1);
  const float* b = F(bias);
  float* o = F(out);
  for (int64_t r = 0; r < R; ++r) std::memcpy(o + r * D, b, static_cast<size_t>(D) * sizeof(float));
}

// out [R, D] += bias.
void AddRows(const torch::Tensor& bias, const torch::Tensor& out) {
  const int64_t R = out.size(0), D = out.size(1);
  const float* b = F(bias);
  float* o = F(out);
  for (int64_t r = 0; r < R; ++r) {
    for (int64_t d = 0; d < D; ++d) o[r * D + d] += b[d];
  }
}

// out = LayerNorm(x) per row (torch's: biased variance, eps inside the root).
void Normalize(const torch::Tensor& x, const torch::nn::LayerNorm& ln, const torch::Tensor& out) {
  const int64_t R = x.size(0), D = x.size(1);
  const float eps = static_cast<float>(ln->options.eps());
  const float* w = F(ln->weight);
  const float* b = F(ln->bias);
  const float* xp = F(x);
  float* o = F(out);
  for (int64_t r = 0; r < R; ++r) {
    const float* xr = xp + r * D;
    float sum = 0;
    for (int64_t d = 0; d < D; ++d) sum += xr[d];
    const float mean = sum / static_cast<float>(D);
    float sq = 0;
    for (int64_t d = 0; d < D; ++d) sq += (xr[d] - mean) * (xr[d] - mean);
    const float inv = 1.0f / std::sqrt(sq / static_cast<float>(D) + eps);
    for (int64_t d = 0; d < D; ++d) o[r * D + d] = (xr[d] - mean) * inv * w[d] + b[d];
  }
}

// A view of `shape` into *storage, which is reallocated only when too small: a lane's batches
// reuse its buffers rather than fault in fresh pages for every batch. The contents are whatever
// the last batch left (zeros at first).
torch::Tensor Fit(torch::Tensor* storage, std::initializer_list<int64_t> shape) {
  int64_t n = 1;
  for (int64_t s : shape) n *= s;
  if (!storage->defined() || storage->numel() < n) *storage = torch::zeros({n}, torch::kFloat32);
  return storage->narrow(0, 0, n).view(shape);
}

// k [groups, T, hd] into kt, the prompt keys' layout of attention_loops.h.
void TransposeKeys(const torch::Tensor& k, const torch::Tensor& kt) {
  const int64_t groups = kt.size(0), blocks = kt.size(1), hd = kt.size(2), T = k.size(-2);
  const float* src = F(k);
  float* dst = F(kt);
  for (int64_t g = 0; g < groups; ++g) {
    for (int64_t j = 0; j < T; ++j) {
      float* block = dst + ((g * blocks + j / kKeyBlock) * hd) * kKeyBlock + j % kKeyBlock;
      const float* key = src + (g * T + j) * hd;
      for (int64_t d = 0; d < hd; ++d) block[d * kKeyBlock] = key[d];
    }
  }
}

}  // namespace

SharedStep::SharedStep(DriverLM model, int64_t S, int64_t max_new) : model_(std::move(model)) {
  const ModelConfig& c = model_->config;
  S_ = S, H_ = c.n_heads, hd_ = c.d_model / c.n_heads, D_ = c.d_model, F_ = c.d_ff;
  V_ = model_->tok_emb->weight.size(0), cap_ = RoundUpToKeyBlock(max_new);
  const size_t L = model_->blocks.size();
  prompt_kt_.resize(L), prompt_v_.resize(L), gen_kt_.resize(L), gen_v_.resize(L), layer_store_.resize(3 * L);
}

void SharedStep::Start(const std::vector<LayerCache>& cache, const torch::Tensor& valid) {
  B_ = valid.size(0), T_ = valid.size(1), R_ = B_ * S_;
  const int64_t N = B_ * H_ * S_, Tp = RoundUpToKeyBlock(T_);
  layout_ = {B_ * H_, S_, T_, Tp, 0, cap_, hd_};
  for (size_t l = 0; l < cache.size(); ++l) {
    prompt_kt_[l] = Fit(&layer_store_[3 * l], {B_ * H_, Tp / kKeyBlock, hd_, kKeyBlock});
    TransposeKeys(cache[l].k.contiguous(), prompt_kt_[l]);
    prompt_v_[l] = cache[l].v.contiguous();
    gen_kt_[l] = Fit(&layer_store_[3 * l + 1], {N, cap_ / kKeyBlock, hd_, kKeyBlock});
    gen_v_[l] = Fit(&layer_store_[3 * l + 2], {N, cap_, hd_});
  }
  const auto v = valid.to(torch::kCPU).to(torch::kUInt8).contiguous();
  valid_.assign(v.data_ptr<uint8_t>(), v.data_ptr<uint8_t>() + B_ * T_);
  padded_ = false;
  for (uint8_t ok : valid_) padded_ = padded_ || ok == 0;
  torch::Tensor* store = store_;
  x_ = Fit(store++, {R_, D_}), h_ = Fit(store++, {R_, D_}), qkv_ = Fit(store++, {R_, 3 * D_});
  q_ = Fit(store++, {N, hd_}), k_ = Fit(store++, {N, hd_}), v_ = Fit(store++, {N, hd_});
  y_ = Fit(store++, {N, hd_}), y_rows_ = Fit(store++, {R_, D_});
  scores_ = Fit(store++, {N, T_ + cap_});
  f_ = Fit(store++, {R_, F_}), logits_ = Fit(store++, {R_, V_});
}

torch::Tensor SharedStep::Forward(const std::vector<int64_t>& ids, const std::vector<int64_t>& pos) {
  ++layout_.G;
  Embed(ids, pos);
  for (size_t l = 0; l < model_->blocks.size(); ++l) Block(l);
  Normalize(x_, model_->ln_f, h_);
  ProductInto(h_, model_->tok_emb->weight, 0.0f, logits_);
  return logits_;
}

void SharedStep::Embed(const std::vector<int64_t>& ids, const std::vector<int64_t>& pos) {
  const float* tok = F(model_->tok_emb->weight);
  const float* at = F(model_->pos_emb->weight);
  float* x = F(x_);
  for (int64_t r = 0; r < R_; ++r) {
    const float* a = tok + ids[static_cast<size_t>(r)] * D_;
    const float* b = at + pos[static_cast<size_t>(r)] * D_;
    for (int64_t d = 0; d < D_; ++d) x[r * D_ + d] = a[d] + b[d];
  }
}

// x += proj(attention(ln1(x))); x += fc2(gelu(fc1(ln2(x)))).
void SharedStep::Block(size_t layer) {
  auto& blk = model_->blocks[layer];
  Normalize(x_, blk->ln1, h_);
  Attention(layer);
  AddRows(blk->proj->bias, x_);
  ProductInto(y_rows_, blk->proj->weight, 1.0f, x_);
  Normalize(x_, blk->ln2, h_);
  RowsOf(blk->fc1->bias, f_);
  ProductInto(h_, blk->fc1->weight, 1.0f, f_);
  torch::gelu_(f_);
  AddRows(blk->fc2->bias, x_);
  ProductInto(f_, blk->fc2->weight, 1.0f, x_);
}

void SharedStep::Attention(size_t layer) {
  auto& blk = model_->blocks[layer];
  RowsOf(blk->qkv->bias, qkv_);
  ProductInto(h_, blk->qkv->weight, 1.0f, qkv_);
  const AttentionLayout& L = layout_;
  const int64_t N = L.rows(), W = L.width(), groups_grain = std::max<int64_t>(1, kRowsPerTask / S_);
  float *q = F(q_), *k = F(k_), *v = F(v_);
  ToHeadRows(q, k, v);
  float* gkt = F(gen_kt_[layer]);
  float* gv = F(gen_v_[layer]);
  AppendGenerated(L, k, v, gkt, gv, 0, N);
  const float scale = static_cast<float>(1.0 / std::sqrt(static_cast<double>(hd_)));
  float* sp = F(scores_);  // [N, W] in the buffer's first N * W floats
  const float* kp = F(prompt_kt_[layer]);
  at::parallel_for(0, L.groups, groups_grain, [&](int64_t g0, int64_t g1) { PromptScores(L, q, kp, scale, sp, g0, g1); });
  MaskPadding(sp);
  at::parallel_for(0, N, kRowsPerTask, [&](int64_t n0, int64_t n1) { GeneratedScores(L, q, gkt, scale, sp, n0, n1); });
  at::parallel_for(0, N, kRowsPerTask, [&](int64_t n0, int64_t n1) { SoftmaxRows(sp, W, n0, n1); });
  const float* ap = sp;  // the weights, in place of the scores
  const float* vp = F(prompt_v_[layer]);
  float* y = F(y_);
  at::parallel_for(0, L.groups, groups_grain, [&](int64_t g0, int64_t g1) { PromptValues(L, ap, vp, y, g0, g1); });
  at::parallel_for(0, N, kRowsPerTask, [&](int64_t n0, int64_t n1) { AddGeneratedValues(L, ap, gv, y, n0, n1); });
  ToTokenRows(y);
}

// Row r = (b, s) of qkv_ ([3, H, hd] each) to the attention rows n = (b, h, s) of q, k, v.
void SharedStep::ToHeadRows(float* q, float* k, float* v) const {
  const float* qkv = F(qkv_);
  const size_t bytes = static_cast<size_t>(hd_) * sizeof(float);
  for (int64_t r = 0; r < R_; ++r) {
    const int64_t b = r / S_, s = r % S_;
    for (int64_t h = 0; h < H_; ++h) {
      const int64_t n = (b * H_ + h) * S_ + s;
      const float* src = qkv + r * 3 * D_ + h * hd_;
      std::memcpy(q + n * hd_, src, bytes);
      std::memcpy(k + n * hd_, src + D_, bytes);
      std::memcpy(v + n * hd_, src + 2 * D_, bytes);
    }
  }
}

// The prompt scores of padded positions to -1e9, as the model's masked_fill (scores: rows W apart).
void SharedStep::MaskPadding(float* scores) const {
  if (!padded_) return;
  const int64_t W = layout_.width();
  for (int64_t n = 0; n < layout_.rows(); ++n) {
    const uint8_t* ok = valid_.data() + (n / (H_ * S_)) * T_;
    for (int64_t j = 0; j < T_; ++j) {
      if (ok[j] == 0) scores[n * W + j] = -1e9f;
    }
  }
}

// The attention rows n = (b, h, s) of y back to the heads of row r = (b, s) of y_rows_.
void SharedStep::ToTokenRows(const float* y) {
  float* yr = F(y_rows_);
  const size_t bytes = static_cast<size_t>(hd_) * sizeof(float);
  for (int64_t r = 0; r < R_; ++r) {
    const int64_t b = r / S_, s = r % S_;
    for (int64_t h = 0; h < H_; ++h) std::memcpy(yr + r * D_ + h * hd_, y + ((b * H_ + h) * S_ + s) * hd_, bytes);
  }
}

}  // namespace navidrive::driver
