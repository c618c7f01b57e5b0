#include <cmath>
#include <cstring>

// after the navidrive headers (see internal/model.h)
#include "driver/internal/sampler.h"

#include <ATen/Parallel.h>

namespace navidrive::driver {

namespace {

// Rows per task of the parallel loops: enough work per task to cover the hand-off.
constexpr int64_t kGrain = 16;

// Prompts with fewer rows than this have their prompt attention done by the loops below rather
// than by batched matrix products: at --k 6 a product per prompt and head is too small for BLAS
// (the batched products were a sixth of the step), at --samples 96 BLAS is faster.
constexpr int64_t kBlasPromptRows = 32;

// One part of the attention, per query row n (row = prompt row x head): G keys / values of
// `block` floats apart, row n's at keys + (n / share) * block. The generated part: every row's
// own, kept in one [N, capacity, hd] buffer each so that a row's are contiguous (share 1); the
// prompt part: the prompt's, shared by its rows (share = rows per prompt). Rows [n0, n1); cloned
// for AVX2 with runtime dispatch (the library is built for the baseline x86-64, and these loops
// are most of the shared-prefix step's own time).
struct AttentionPart {
  const float* keys;  // or values
  int64_t G, block, hd;
  float* att;  // scores / weights, row stride `stride`
  int64_t stride;
  int64_t share = 1;
};

// Eight floats, a vector register under AVX2 (two under the baseline's SSE).
typedef float Float8 __attribute__((vector_size(32)));

// Row n's scores: q . k in eight partial sums, then scaled.
__attribute__((always_inline)) inline void RowScores(const AttentionPart& p, const float* qn, const float* kn,
                                                     float scale, float* att) {
  const int64_t hd = p.hd;
  for (int64_t j = 0; j < p.G; ++j, kn += hd) {
    Float8 acc = {};
    int64_t d = 0;
    for (; d + 8 <= hd; d += 8) {
      Float8 qv, kv;
      std::memcpy(&qv, qn + d, sizeof qv);
      std::memcpy(&kv, kn + d, sizeof kv);
      acc += qv * kv;
    }
    for (; d < hd; ++d) acc[0] += qn[d] * kn[d];
    att[j] = scale * (((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7])));
  }
}

// Row n's y += sum_j att[j] * values[j], the sum kept in registers (a local array, which cannot
// alias the values) and added in the same order as into y itself.
template <int HD>
__attribute__((always_inline)) inline void RowValues(const AttentionPart& p, const float* att, const float* vn,
                                                     float* yn) {
  if constexpr (HD > 0) {
    float acc[HD];
    for (int d = 0; d < HD; ++d) acc[d] = yn[d];
    for (int64_t j = 0; j < p.G; ++j, vn += HD) {
      const float a = att[j];
      for (int d = 0; d < HD; ++d) acc[d] += a * vn[d];
    }
    for (int d = 0; d < HD; ++d) yn[d] = acc[d];
  } else {
    for (int64_t j = 0; j < p.G; ++j, vn += p.hd) {
      const float a = att[j];
      for (int64_t d = 0; d < p.hd; ++d) yn[d] += a * vn[d];
    }
  }
}

__attribute__((target_clones("avx2", "default"))) void PartScores(const AttentionPart& p, const float* q, float scale,
                                                                  int64_t n0, int64_t n1) {
  for (int64_t n = n0; n < n1; ++n) {
    const float* qn = q + n * p.hd;
    const float* kn = p.keys + (n / p.share) * p.block;
    float* att = p.att + n * p.stride;
    RowScores(p, qn, kn, scale, att);
  }
}

// y [N, hd] += sum_j att[n, j] * values[n, j, :].
__attribute__((target_clones("avx2", "default"))) void AddPartValues(const AttentionPart& p, float* y, int64_t n0,
                                                                     int64_t n1) {
  for (int64_t n = n0; n < n1; ++n) {
    float* yn = y + n * p.hd;
    const float* vn = p.keys + (n / p.share) * p.block;
    const float* att = p.att + n * p.stride;
    if (p.hd == 32) {
      RowValues<32>(p, att, vn, yn);
    } else {
      RowValues<0>(p, att, vn, yn);
    }
  }
}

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
    for (auto& c : s.cache) s.prompt_k.push_back(c.k.contiguous()), s.prompt_v.push_back(c.v.contiguous());
    s.cache.clear();
    s.prompt_pad = b.valid.logical_not().view({b.valid.size(0), 1, 1, T});
    s.padded = s.prompt_pad.any().item<bool>();
    const int64_t B = b.ids.size(0), H = model_->config.n_heads, hd = model_->config.d_model / H;
    for (size_t l = 0; l < s.prompt_k.size(); ++l) {
      s.gen_k.push_back(torch::empty({B * H * S, max_new_, hd}, s.prompt_k[l].options()));
      s.gen_v.push_back(torch::empty({B * H * S, max_new_, hd}, s.prompt_k[l].options()));
    }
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
      const int t = PickToken(L + r * V, V, allowed[r], &row, options_.pick, &lp, bound);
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
    s->logits = model_->Logits(model_->ln_f(x).select(1, 0));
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
  const torch::Tensor& pk = s->prompt_k[layer];
  const torch::Tensor& pv = s->prompt_v[layer];
  const int64_t B = pk.size(0), H = pk.size(1), T = pk.size(2), hd = pk.size(3);
  const int64_t R = x.size(0), S = R / B, D = H * hd;
  auto qkv = blk->qkv(blk->ln1(x)).view({B, S, 3, H, hd}).permute({2, 0, 3, 1, 4});  // [3, B, H, S, hd]
  auto q = qkv[0].contiguous();
  const int64_t N = B * H * S, G = s->generated + 1, cap = s->gen_k[layer].size(1);
  // this step's keys / values at position G - 1 of every row
  s->gen_k[layer].select(1, G - 1).view({B, H, S, hd}).copy_(qkv[1]);
  s->gen_v[layer].select(1, G - 1).view({B, H, S, hd}).copy_(qkv[2]);
  const float scale = static_cast<float>(1.0 / std::sqrt(static_cast<double>(hd)));
  const float* qp = q.data_ptr<float>();
  const bool loops = S < kBlasPromptRows;
  auto scores = torch::empty({B, H, S, T + G}, q.options());
  auto prompt_scores = scores.narrow(3, 0, T);
  if (loops) {
    const AttentionPart keys{pk.data_ptr<float>(), T, T * hd, hd, scores.data_ptr<float>(), T + G, S};
    at::parallel_for(0, N, kGrain, [&](int64_t n0, int64_t n1) { PartScores(keys, qp, scale, n0, n1); });
    if (s->padded) prompt_scores.masked_fill_(s->prompt_pad, -1e9);
  } else {
    auto raw = torch::matmul(q, pk.transpose(-2, -1)) * scale;
    prompt_scores.copy_(s->padded ? raw.masked_fill(s->prompt_pad, -1e9) : raw);
  }
  const AttentionPart keys{s->gen_k[layer].data_ptr<float>(), G, cap * hd, hd, scores.data_ptr<float>() + T, T + G};
  at::parallel_for(0, N, kGrain, [&](int64_t n0, int64_t n1) { PartScores(keys, qp, scale, n0, n1); });
  auto att = torch::softmax(scores, -1);
  // y [B, H, S, hd]: the prompt part by BLAS (or zeros for the loops to add it to), then the
  // generated part added to it
  auto y = loops ? torch::zeros({B, H, S, hd}, q.options()) : torch::matmul(att.narrow(3, 0, T), pv).contiguous();
  float* ap = att.data_ptr<float>();
  std::vector<AttentionPart> values;
  if (loops) values.push_back({pv.data_ptr<float>(), T, T * hd, hd, ap, T + G, S});
  values.push_back({s->gen_v[layer].data_ptr<float>(), G, cap * hd, hd, ap + T, T + G});
  float* yp = y.data_ptr<float>();
  for (const AttentionPart& part : values) {
    at::parallel_for(0, N, kGrain, [&](int64_t n0, int64_t n1) { AddPartValues(part, yp, n0, n1); });
  }
  y = y.permute({0, 2, 1, 3}).reshape({R, 1, D});
  auto h = x + blk->proj(y);
  return h + blk->fc2(torch::gelu(blk->fc1(blk->ln2(h))));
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
