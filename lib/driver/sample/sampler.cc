#include "driver/sample/sampler.h"

#include "driver/sample/shared_step.h"

#include <ATen/Parallel.h>

namespace navidrive::driver {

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
    if (!shared_) shared_ = std::make_unique<SharedStep>(model_, S, max_new_);
    shared_->Start(s.cache, b.valid);
    s.cache.clear();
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
    rows[r].rng.Seed(SeedFor(options_.seed, tokens[r / S], options_.first_row + k));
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
  at::parallel_for(0, R, kRowsPerTask, [&](int64_t r0, int64_t r1) {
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
  if (options_.shared_prefix) {
    s->logits = shared_->Forward(next, s->next_pos);
    for (auto& p : s->next_pos) ++p;
    return;
  }
  const int64_t R = static_cast<int64_t>(next.size());
  auto ids = torch::from_blob(const_cast<int64_t*>(next.data()), {R, 1}, torch::kLong).clone().to(device_);
  auto pos = torch::from_blob(s->next_pos.data(), {R, 1}, torch::kLong).clone().to(device_);
  for (auto& p : s->next_pos) ++p;
  s->valid = torch::cat({s->valid, torch::ones({R, 1}, torch::TensorOptions().dtype(torch::kBool).device(device_))}, 1);
  auto hs = model_->Hidden(ids, pos, s->valid, Prefix{}, &s->cache);
  s->logits = model_->Logits(hs.select(1, 0));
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
