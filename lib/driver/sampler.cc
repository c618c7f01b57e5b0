#include <cmath>
#include <cstring>

// after the navidrive headers (see internal/model.h)
#include "driver/internal/sampler.h"

#include "driver/internal/attention_loops.h"
#include "driver/internal/cpu_gemm.h"

#include <ATen/Parallel.h>

namespace navidrive::driver {

namespace {

// Rows per task of the parallel loops: enough work per task to cover the hand-off.
constexpr int64_t kGrain = 16;

// Prompts with fewer rows than this have their prompt attention done by the loops
// (attention_loops.h) rather than by batched matrix products: at --k 6 a product per prompt and
// head is too small for BLAS, at --samples 96 BLAS is faster.
constexpr int64_t kBlasPromptRows = 32;

// x [..., in] times weight [out, in] transposed, plus bias (if defined): the decode step's
// products by CpuGemmNT (cpu_gemm.h) where it is there, torch's otherwise.
torch::Tensor StepLinear(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias) {
  const int64_t out = weight.size(0), in = weight.size(1), M = x.numel() / in;
  const auto xc = x.contiguous();
  auto y = bias.defined() ? bias.expand({M, out}).contiguous() : torch::empty({M, out}, x.options());
  if (!CpuGemmNT(M, out, in, xc.data_ptr<float>(), weight.data_ptr<float>(), bias.defined() ? 1.0f : 0.0f,
                 y.data_ptr<float>())) {
    return torch::linear(x, weight, bias);
  }
  std::vector<int64_t> shape = x.sizes().vec();
  shape.back() = out;
  return y.view(shape);
}

torch::Tensor StepLinear(const torch::Tensor& x, const torch::nn::Linear& l) { return StepLinear(x, l->weight, l->bias); }

}  // namespace

Sampler::Sampler(DriverLM model, const Tokenizer& tok, OutputGrammar* grammar, SamplerOptions options,
                 torch::Device device)
    : model_(std::move(model)),
      tok_(tok),
      grammar_(grammar),
      options_(options),
      device_(device),
      max_new_(grammar->MaxBytes() + 1) {
  // The generated part of the shared-prefix attention is a loop over host memory.
  if (!device_.is_cpu()) options_.shared_prefix = false;
  if (options_.constrained && options_.max_step_m > 0) bound_.emplace(options_.max_step_m, options_.target);
}

Sampler::Step Sampler::Prefill(const Batch& b, const std::vector<int64_t>& prompt_len) {
  const int64_t S = options_.rows_per_prompt, T = b.ids.size(1);
  const bool shared = options_.shared_prefix;
  Step s;
  s.cache.resize(static_cast<size_t>(model_->config.n_layers));
  for (auto& c : s.cache) c.capacity = shared ? T : T + max_new_;
  auto h = model_->Hidden(b.ids, b.pos, b.valid, b.prefix, &s.cache);
  s.logits = model_->Logits(h.select(1, T - 1)).repeat_interleave(S, 0);  // [R, V]
  for (int64_t len : prompt_len) s.next_pos.insert(s.next_pos.end(), S, len);
  if (shared) {
    const int64_t B = b.ids.size(0), H = model_->config.n_heads, hd = model_->config.d_model / H;
    const int64_t cap = RoundUpToKeyBlock(max_new_);
    for (auto& c : s.cache) {  // c.k, c.v [B, H, T, hd]
      auto kt = torch::zeros({B, H, hd, RoundUpToKeyBlock(T)}, c.k.options());
      kt.narrow(3, 0, T).copy_(c.k.transpose(-2, -1));
      s.prompt_kt.push_back(kt);
      s.prompt_v.push_back(c.v.contiguous());
      s.gen_kt.push_back(torch::zeros({B * H * S, cap / kKeyBlock, hd, kKeyBlock}, kt.options()));
      s.gen_v.push_back(torch::empty({B * H * S, cap, hd}, kt.options()));
    }
    s.cache.clear();
    s.prompt_pad = b.valid.logical_not().view({b.valid.size(0), 1, 1, T});
    s.padded = s.prompt_pad.any().item<bool>();
    return s;
  }
  for (auto& c : s.cache) c.k = c.k.repeat_interleave(S, 0), c.v = c.v.repeat_interleave(S, 0);
  s.valid = b.valid.repeat_interleave(S, 0);
  return s;
}

std::vector<DecodeRow> Sampler::StartRows(const std::vector<std::string>& tokens,
                                          const std::vector<double>& speeds_mps) const {
  const int S = options_.rows_per_prompt;
  std::vector<DecodeRow> rows(tokens.size() * S);
  for (size_t r = 0; r < rows.size(); ++r) {
    const int k = static_cast<int>(r % S);
    rows[r].greedy = options_.greedy_first && k == 0;
    rows[r].rng.seed(SeedFor(options_.seed, tokens[r / S], k));
    rows[r].state = grammar_->Start();
    if (bound_) rows[r].bound = bound_->Start(r / S < speeds_mps.size() ? speeds_mps[r / S] : 0.0);
  }
  return rows;
}

bool Sampler::PickStep(const torch::Tensor& logits, std::vector<DecodeRow>* rows, std::vector<int64_t>* next) {
  auto lcpu = logits.to(torch::kCPU).to(torch::kFloat32).contiguous();
  const float* L = lcpu.data_ptr<float>();
  const torch::Tensor norm = options_.pick.logprob ? torch::logsumexp(lcpu, 1).contiguous() : torch::Tensor();
  const float* Z = norm.defined() ? norm.data_ptr<float>() : nullptr;
  const int V = tok_.vocab_size();
  const int64_t R = static_cast<int64_t>(rows->size());
  next->assign(rows->size(), Tokenizer::kEos);
  // The grammar's caches are filled here, so that the rows' picks below only read them.
  std::vector<const std::vector<int>*> allowed(rows->size(), nullptr), transitions(rows->size(), nullptr);
  int64_t picks = 0;
  const PickBound bound{bound_ ? &*bound_ : nullptr, &tok_};
  for (int64_t r = 0; r < R; ++r) {
    const DecodeRow& row = (*rows)[r];
    if (row.done) continue;
    ++picks;
    if (!options_.constrained) continue;
    transitions[r] = &grammar_->TokenTransitions(row.state, tok_);
    allowed[r] = &grammar_->AllowedIds(row.state, tok_);
  }
  at::parallel_for(0, R, kGrain, [&](int64_t r0, int64_t r1) {
    for (int64_t r = r0; r < r1; ++r) {
      DecodeRow& row = (*rows)[r];
      if (row.done) continue;
      double lp = 0;
      const int t = PickToken(L + r * V, V, allowed[r], &row, options_.pick, &lp, bound, Z != nullptr ? Z + r : nullptr);
      row.logprob += lp;
      if (t == Tokenizer::kEos) {
        row.done = true;
        continue;
      }
      row.ids.push_back(t);
      if (transitions[r] != nullptr) row.state = (*transitions[r])[t];
      (*next)[r] = t;
    }
  });
  generated_ += picks;
  for (const DecodeRow& row : *rows) {
    if (!row.done) return true;
  }
  return false;
}

void Sampler::Advance(const std::vector<int64_t>& next, Step* s) {
  const int64_t R = static_cast<int64_t>(next.size());
  auto ids = torch::from_blob(const_cast<int64_t*>(next.data()), {R, 1}, torch::kLong).clone().to(device_);
  auto pos = torch::from_blob(s->next_pos.data(), {R, 1}, torch::kLong).clone().to(device_);
  for (auto& p : s->next_pos) ++p;
  if (options_.shared_prefix) {
    auto x = model_->tok_emb(ids) + model_->pos_emb(pos);
    for (size_t l = 0; l < model_->blocks.size(); ++l) x = SharedBlock(l, x, s);
    ++s->generated;
    s->logits = StepLinear(model_->ln_f(x).select(1, 0), model_->tok_emb->weight, torch::Tensor());
    return;
  }
  s->valid = torch::cat({s->valid, torch::ones({R, 1}, torch::TensorOptions().dtype(torch::kBool).device(device_))}, 1);
  auto hs = model_->Hidden(ids, pos, s->valid, Prefix{}, &s->cache);
  s->logits = model_->Logits(hs.select(1, 0));
}

// One transformer block over the rows' new tokens x [R, 1, D] (BlockImpl::forward's arithmetic
// with the attention split into the shared prompt part and the rows' own generated part).
torch::Tensor Sampler::SharedBlock(size_t layer, const torch::Tensor& x, Step* s) {
  auto& blk = model_->blocks[layer];
  const torch::Tensor& pkt = s->prompt_kt[layer];  // [B, H, hd, Tp]
  const torch::Tensor& pv = s->prompt_v[layer];    // [B, H, T, hd]
  const int64_t B = pkt.size(0), H = pkt.size(1), hd = pkt.size(2), T = pv.size(2);
  const int64_t R = x.size(0), S = R / B, D = H * hd;
  const AttentionLayout L{B * H, S, T, pkt.size(3), s->generated + 1, s->gen_v[layer].size(1), hd};
  const int64_t N = L.rows(), groups_grain = std::max<int64_t>(1, kGrain / S);
  // [3, B, H, S, hd]: q, then this step's keys / values, stored at position G - 1 of every row
  auto qkv = StepLinear(blk->ln1(x), blk->qkv).view({B, S, 3, H, hd}).permute({2, 0, 3, 1, 4}).contiguous();
  const float* qp = qkv.data_ptr<float>();
  float* gkt = s->gen_kt[layer].data_ptr<float>();
  float* gv = s->gen_v[layer].data_ptr<float>();
  at::parallel_for(0, N, kGrain, [&](int64_t n0, int64_t n1) { AppendGenerated(L, qp + N * hd, qp + 2 * N * hd, gkt, gv, n0, n1); });
  const float scale = static_cast<float>(1.0 / std::sqrt(static_cast<double>(hd)));
  const bool loops = S < kBlasPromptRows;
  auto scores = torch::empty({B, H, S, L.width()}, qkv.options());
  float* sp = scores.data_ptr<float>();
  auto prompt_scores = scores.narrow(3, 0, T);
  if (loops) {
    const float* kp = pkt.data_ptr<float>();
    at::parallel_for(0, L.groups, groups_grain, [&](int64_t g0, int64_t g1) { PromptScores(L, qp, kp, scale, sp, g0, g1); });
    if (s->padded) prompt_scores.masked_fill_(s->prompt_pad, -1e9);
  } else {
    auto raw = torch::matmul(qkv[0], pkt).narrow(3, 0, T) * scale;
    prompt_scores.copy_(s->padded ? raw.masked_fill(s->prompt_pad, -1e9) : raw);
  }
  at::parallel_for(0, N, kGrain, [&](int64_t n0, int64_t n1) { GeneratedScores(L, qp, gkt, scale, sp, n0, n1); });
  auto att = torch::softmax(scores, -1);
  const float* ap = att.data_ptr<float>();
  // y [B, H, S, hd]: the prompt part, then the generated part added to it
  torch::Tensor y;
  if (loops) {
    y = torch::empty({B, H, S, hd}, qkv.options());
    const float* vp = pv.data_ptr<float>();
    float* yp = y.data_ptr<float>();
    at::parallel_for(0, L.groups, groups_grain, [&](int64_t g0, int64_t g1) { PromptValues(L, ap, vp, yp, g0, g1); });
  } else {
    y = torch::matmul(att.narrow(3, 0, T), pv).contiguous();
  }
  float* yp = y.data_ptr<float>();
  at::parallel_for(0, N, kGrain, [&](int64_t n0, int64_t n1) { AddGeneratedValues(L, ap, gv, yp, n0, n1); });
  y = y.permute({0, 2, 1, 3}).reshape({R, 1, D});
  auto h = x + StepLinear(y, blk->proj);
  return h + StepLinear(torch::gelu(StepLinear(blk->ln2(h), blk->fc1)), blk->fc2);
}

std::vector<DecodeRow> Sampler::Decode(const Batch& b, const std::vector<int64_t>& prompt_len,
                                       const std::vector<std::string>& tokens, const std::vector<double>& speeds_mps) {
  Step s = Prefill(b, prompt_len);
  std::vector<DecodeRow> rows = StartRows(tokens, speeds_mps);
  std::vector<int64_t> next;
  for (int step = 0; step < max_new_; ++step) {
    if (!PickStep(s.logits, &rows, &next) || step + 1 == max_new_) break;
    Advance(next, &s);
  }
  return rows;
}

}  // namespace navidrive::driver
