// The ego-MLP baseline as a DriverModel: the numeric ego features (no text) -> the 12 waypoints,
// trained on the mean Euclidean error per waypoint; one candidate per clip.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <numeric>

#include "driver/train/collective.h"
#include "driver/driver_model.h"
#include "driver/train/metrics_log.h"
#include "util/file.h"
#include "util/logging.h"
#include "util/rng.h"
#include "driver/model/batch.h"
#include "driver/model/checkpoint.h"
#include "driver/model/ego_norm.h"
#include "driver/train/schedule.h"

namespace navidrive::driver {

void SetEgoNormalization(const torch::Tensor& train_features, torch::Tensor& mean, torch::Tensor& std) {
  torch::NoGradGuard g;
  auto m = train_features.mean(0);
  auto s = train_features.size(0) > 1 ? train_features.std(0).clamp_min(1e-2) : torch::ones_like(m);
  m.slice(0, kCommandFeatureBegin, kNumEgoFeatures).zero_();
  s.slice(0, kCommandFeatureBegin, kNumEgoFeatures).fill_(1.0);
  mean.copy_(m);
  std.copy_(s);
}

namespace {

torch::Tensor EgoTargets(const std::vector<Example>& ex) {
  std::vector<float> f;
  for (const Example& e : ex) {
    for (int i = 0; i < kNumFuture; ++i) {
      f.push_back(static_cast<float>(e.wp_future[3 * i])), f.push_back(static_cast<float>(e.wp_future[3 * i + 1]));
    }
  }
  return torch::from_blob(f.data(), {static_cast<int64_t>(ex.size()), 2 * kNumFuture}, torch::kFloat32).clone();
}

// Mean Euclidean error per waypoint: the metric itself (eps keeps the gradient at 0 finite).
torch::Tensor MeanWaypointError(const torch::Tensor& pred, const torch::Tensor& truth, double eps) {
  auto diff = (pred - truth).view({-1, kNumFuture, 2});
  return (diff.pow(2).sum(-1) + eps).sqrt().mean();
}

class MlpTraining {
 public:
  // config: the config.json text the weights are tied to; root: this process writes them.
  MlpTraining(const TrainOptions& o, const TrainingSet& data, std::string config, bool root)
      : o_(o), data_(data), config_(std::move(config)), root_(root), model_(nullptr) {}

  Status Run() {
    Setup();
    const auto t0 = std::chrono::steady_clock::now();
    for (int epoch = 0; epoch < o_.epochs; ++epoch) NAVI_RETURN_IF_ERROR(Epoch(epoch));
    sum_.steps = step_;
    sum_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!root_) return Status::Ok();
    NAVI_RETURN_IF_ERROR(metrics_.Write(o_.out_dir));
    return SaveCheckpoint((std::filesystem::path(o_.out_dir) / "model.pt").string(), *model_, Fingerprint(config_),
                          nullptr, o_.epochs, step_);
  }

  const TrainSummary& summary() const { return sum_; }

 private:
  // Seeded initialization, the normalization and output scale from the training set.
  void Setup() {
    torch::manual_seed(o_.seed);
    model_ = EgoMlp(o_.model);
    x_ = EgoFeatures(data_.train), y_ = EgoTargets(data_.train);
    {
      torch::NoGradGuard g;
      SetEgoNormalization(x_, model_->in_mean, model_->in_std);
      model_->out_scale.copy_(y_.abs().mean(0).clamp_min(0.1));
    }
    sum_.parameters = CountParameters(*model_);
    sum_.examples = static_cast<int64_t>(data_.train.size());
    opt_ = MakeOptimizer(*model_, o_);
    n_ = x_.size(0), bs_ = std::max(1, o_.batch_size);
    steps_per_epoch_ = (n_ + bs_ - 1) / bs_;
    total_ = steps_per_epoch_ * o_.epochs;
    rng_.Seed(Rng::Mix(o_.seed));
  }

  Status Epoch(int epoch) {
    std::vector<int64_t> perm(n_);
    std::iota(perm.begin(), perm.end(), 0);
    rng_.Shuffle(std::span<int64_t>(perm));
    auto idx = torch::from_blob(perm.data(), {n_}, torch::kLong).clone();
    double epoch_loss = 0;
    for (int64_t s = 0; s < steps_per_epoch_; ++s, ++step_) {
      NAVI_ASSIGN_OR_RETURN(const double l, Step(epoch, idx.slice(0, s * bs_, std::min(n_, (s + 1) * bs_))));
      epoch_loss += l;
    }
    const std::string val_text = Validate(epoch);
    if ((epoch + 1) % std::max(1, o_.epochs / 10) == 0 || epoch + 1 == o_.epochs) {
      log::Info("mlp epoch {}/{}: train ADE {:.3f} m{}", epoch + 1, o_.epochs, epoch_loss / steps_per_epoch_, val_text);
    }
    return Status::Ok();
  }

  Result<double> Step(int epoch, const torch::Tensor& rows) {
    auto loss = MeanWaypointError(model_->forward(x_.index_select(0, rows)), y_.index_select(0, rows), 1e-6);
    opt_->zero_grad();
    loss.backward();
    torch::nn::utils::clip_grad_norm_(model_->parameters(), o_.clip_norm);
    const double lr = LrAt(o_, step_, total_);
    SetLr(*opt_, lr);
    opt_->step();
    const double l = loss.item<double>();
    if (!std::isfinite(l)) return Status::Internal("non-finite MLP loss at epoch {}, step {}", epoch + 1, step_);
    sum_.step_losses.push_back(l);
    metrics_.AddTrain(epoch + 1, step_, lr, l, rows.size(0), std::nullopt);
    return l;
  }

  // The validation ADE row, and its text for the epoch's log line ("" without validation).
  std::string Validate(int epoch) {
    if (data_.val.empty()) return "";
    torch::NoGradGuard g;
    auto d = (model_->forward(EgoFeatures(data_.val)) - EgoTargets(data_.val)).view({-1, kNumFuture, 2});
    const double vl = d.pow(2).sum(-1).sqrt().mean().item<double>();
    sum_.val_losses.push_back(vl);
    metrics_.AddVal(epoch + 1, step_, vl);
    return fmt::format(", val ADE {:.3f} m", vl);
  }

  const TrainOptions& o_;
  const TrainingSet& data_;
  const std::string config_;
  const bool root_;
  EgoMlp model_;
  torch::Tensor x_, y_;
  std::unique_ptr<torch::optim::AdamW> opt_;
  int64_t n_ = 0, bs_ = 1, steps_per_epoch_ = 0, total_ = 0, step_ = 0;
  Rng rng_;
  MetricsLog metrics_;
  TrainSummary sum_;
};

class MlpModel final : public DriverModel {
 public:
  // No text: neither reasoning nor images, and waypoints are what it regresses.
  PromptOptions TrainingPrompt(const TrainOptions& o) const override {
    PromptOptions p = o.prompt;
    p.reason = false, p.image = false, p.target = Target::kWaypoints;
    return p;
  }

  // Not split over the ranks (a few thousand parameters, full batches in milliseconds): every
  // rank trains the same model, rank 0 writes it.
  Result<TrainSummary> Train(const TrainOptions& o, const TrainingSet& data, Collective& ranks) override {
    const std::string config = ConfigJson(o.model, data.prompt, "");
    if (ranks.root()) {
      NAVI_RETURN_IF_ERROR(WriteFileAtomic((std::filesystem::path(o.out_dir) / "config.json").string(), config));
    }
    MlpTraining training(o, data, config, ranks.root());
    NAVI_RETURN_IF_ERROR(training.Run());
    return training.summary();
  }

  Status Predict(const PredictOptions&, std::span<const ModelDir> models, const std::vector<Example>& ex,
                 PredictionsWriter* out, PredictSummary* sum) override {
    const ModelDir& saved = models.front();  // predict.cc refuses an ensemble of MLPs
    EgoMlp model(saved.model);
    NAVI_RETURN_IF_ERROR(LoadWeights(saved.WeightsPath(), *model, Fingerprint(saved.config_json)));
    torch::NoGradGuard g;
    model->eval();
    auto pred = model->forward(EgoFeatures(ex)).to(torch::kFloat64).contiguous();
    const double* p = pred.data_ptr<double>();
    for (size_t i = 0; i < ex.size(); ++i) {
      Pairs xy;
      std::copy(p + kTargetValues * i, p + kTargetValues * (i + 1), xy.begin());
      NAVI_RETURN_IF_ERROR(out->AppendRow(ex[i].token, {}, {}, {xy}, 0));
    }
    sum->rows = sum->candidates = static_cast<int64_t>(ex.size());
    return Status::Ok();
  }
};

}  // namespace

std::unique_ptr<DriverModel> NewMlpModel() { return std::make_unique<MlpModel>(); }

}  // namespace navidrive::driver
