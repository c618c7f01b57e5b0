// after the navidrive headers (see internal/model.h)
#include "driver/internal/sampler.h"

namespace navidrive::driver {

Sampler::Sampler(DriverLM model, const Tokenizer& tok, OutputGrammar* grammar, SamplerOptions options,
                 torch::Device device)
    : model_(std::move(model)),
      tok_(tok),
      grammar_(grammar),
      options_(options),
      device_(device),
      max_new_(grammar->MaxBytes() + 1) {}

Sampler::Step Sampler::Prefill(const Batch& b, const std::vector<int64_t>& prompt_len) {
  const int64_t S = options_.rows_per_prompt, T = b.ids.size(1);
  Step s;
  s.cache.resize(static_cast<size_t>(model_->config.n_layers));
  for (auto& c : s.cache) c.capacity = T + max_new_;
  auto h = model_->Hidden(b.ids, b.pos, b.valid, b.prefix, &s.cache);
  s.logits = model_->Logits(h.select(1, T - 1)).repeat_interleave(S, 0);  // [R, V]
  for (auto& c : s.cache) c.k = c.k.repeat_interleave(S, 0), c.v = c.v.repeat_interleave(S, 0);
  s.valid = b.valid.repeat_interleave(S, 0);
  for (int64_t len : prompt_len) s.next_pos.insert(s.next_pos.end(), S, len);
  return s;
}

std::vector<DecodeRow> Sampler::StartRows(const std::vector<std::string>& tokens) const {
  const int S = options_.rows_per_prompt;
  std::vector<DecodeRow> rows(tokens.size() * S);
  for (size_t r = 0; r < rows.size(); ++r) {
    const int k = static_cast<int>(r % S);
    rows[r].greedy = options_.greedy_first && k == 0;
    rows[r].rng.seed(SeedFor(options_.seed, tokens[r / S], k));
    rows[r].state = grammar_->Start();
  }
  return rows;
}

bool Sampler::PickStep(const torch::Tensor& logits, std::vector<DecodeRow>* rows, std::vector<int64_t>* next) {
  auto lcpu = logits.to(torch::kCPU).to(torch::kFloat32).contiguous();
  const float* L = lcpu.data_ptr<float>();
  const int V = tok_.vocab_size();
  next->assign(rows->size(), Tokenizer::kEos);
  bool all_done = true;
  for (size_t r = 0; r < rows->size(); ++r) {
    DecodeRow& row = (*rows)[r];
    if (row.done) continue;
    const std::vector<int>* allowed = options_.constrained ? &grammar_->TokenTransitions(row.state, tok_) : nullptr;
    double lp = 0;
    const int t = PickToken(L + r * V, V, allowed, &row, options_.pick, &lp);
    row.logprob += lp;
    ++generated_;
    if (t == Tokenizer::kEos) {
      row.done = true;
      continue;
    }
    row.ids.push_back(t);
    if (allowed != nullptr) row.state = (*allowed)[t];
    (*next)[r] = t;
    all_done = false;
  }
  return !all_done;
}

void Sampler::Advance(const std::vector<int64_t>& next, Step* s) {
  const int64_t R = static_cast<int64_t>(next.size());
  auto ids = torch::from_blob(const_cast<int64_t*>(next.data()), {R, 1}, torch::kLong).clone().to(device_);
  auto pos = torch::from_blob(s->next_pos.data(), {R, 1}, torch::kLong).clone().to(device_);
  s->valid = torch::cat({s->valid, torch::ones({R, 1}, torch::TensorOptions().dtype(torch::kBool).device(device_))}, 1);
  auto hs = model_->Hidden(ids, pos, s->valid, Prefix{}, &s->cache);
  s->logits = model_->Logits(hs.select(1, 0));
  for (auto& p : s->next_pos) ++p;
}

std::vector<DecodeRow> Sampler::Decode(const Batch& b, const std::vector<int64_t>& prompt_len,
                                       const std::vector<std::string>& tokens) {
  Step s = Prefill(b, prompt_len);
  std::vector<DecodeRow> rows = StartRows(tokens);
  std::vector<int64_t> next;
  for (int step = 0; step < max_new_; ++step) {
    if (!PickStep(s.logits, &rows, &next) || step + 1 == max_new_) break;
    Advance(next, &s);
  }
  return rows;
}

}  // namespace navidrive::driver
