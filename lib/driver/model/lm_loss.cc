#include "driver/model/lm_loss.h"

namespace navidrive::driver {

namespace {

// Logits at the positions that predict the batch's target tokens [n_targets, V].
torch::Tensor TargetLogits(DriverLM& model, const Batch& b) {
  return model->Logits(model->HiddenAt(b.ids, b.pos, b.valid, b.prefix, b.target_index, b.target_first));
}

}  // namespace

torch::Tensor SumNll(DriverLM& model, const Batch& b) {
  return torch::nn::functional::cross_entropy(
      TargetLogits(model, b), b.targets, torch::nn::functional::CrossEntropyFuncOptions().reduction(torch::kSum));
}

std::vector<double> RowLogprobs(DriverLM& model, const Batch& b) {
  auto lp = torch::log_softmax(TargetLogits(model, b), -1).gather(1, b.targets.unsqueeze(1)).squeeze(1);
  auto row = torch::div(b.target_index, b.ids.size(1), "floor");
  auto sums = torch::zeros({b.ids.size(0)}, lp.options().dtype(torch::kFloat64)).index_add_(0, row, lp.to(torch::kFloat64));
  sums = sums.to(torch::kCPU).contiguous();
  return std::vector<double>(sums.data_ptr<double>(), sums.data_ptr<double>() + sums.numel());
}

}  // namespace navidrive::driver
