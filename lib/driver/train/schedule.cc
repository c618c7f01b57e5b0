#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "driver/train/schedule.h"

namespace navidrive::driver {

double LrAt(const TrainOptions& o, int64_t step, int64_t total) {
  const int64_t warm = std::max<int64_t>(1, static_cast<int64_t>(o.warmup_frac * total));
  if (step < warm) return o.lr * static_cast<double>(step + 1) / static_cast<double>(warm);
  const double p = std::min(1.0, static_cast<double>(step - warm) / std::max<int64_t>(1, total - warm));
  return o.lr * (o.min_lr_frac + (1 - o.min_lr_frac) * 0.5 * (1 + std::cos(M_PI * p)));
}

void SetLr(torch::optim::Optimizer& opt, double lr) {
  for (auto& g : opt.param_groups()) static_cast<torch::optim::AdamWOptions&>(g.options()).lr(lr);
}

std::unique_ptr<torch::optim::AdamW> MakeOptimizer(torch::nn::Module& m, const TrainOptions& o) {
  std::vector<torch::Tensor> decay, no_decay;
  for (const auto& p : m.named_parameters()) {
    (p.value().dim() >= 2 && p.key().find("pos_emb") == std::string::npos ? decay : no_decay).push_back(p.value());
  }
  std::vector<torch::optim::OptimizerParamGroup> groups;
  groups.emplace_back(decay, std::make_unique<torch::optim::AdamWOptions>(
                                 torch::optim::AdamWOptions(o.lr).betas({0.9, 0.95}).weight_decay(o.weight_decay)));
  groups.emplace_back(no_decay, std::make_unique<torch::optim::AdamWOptions>(
                                    torch::optim::AdamWOptions(o.lr).betas({0.9, 0.95}).weight_decay(0.0)));
  return std::make_unique<torch::optim::AdamW>(groups, torch::optim::AdamWOptions(o.lr));
}

}  // namespace navidrive::driver
