// Internal to lib/driver: the interface a Driver model kind implements — how it is trained and
// how it predicts — and the one place a ModelKind picks the implementation (MakeDriverModel).
// Train and Predict (train.cc, predict.cc) do what every kind shares: options, examples, the
// predictions shard. Adding a kind: a ModelKind value, an implementation file, one case below.
#pragma once

#include <memory>
#include <span>
#include <vector>

#include "driver/data/dataset.h"
#include "driver/driver.h"
#include "driver/model/model_dir.h"
#include "driver/options.h"
#include "driver/sample/predictions_writer.h"
#include "util/status.h"

namespace navidrive::driver {

class Collective;


class DriverModel {
 public:
  virtual ~DriverModel() = default;
  // The prompt this kind is trained on, given the one the options ask for.
  virtual PromptOptions TrainingPrompt(const TrainOptions& o) const = 0;
  // Trains into o.out_dir (which exists): config.json, the weights and metrics.csv, written by
  // rank 0 of `ranks` alone (collective.h; world size 1 without data parallelism).
  virtual Result<TrainSummary> Train(const TrainOptions& o, const TrainingSet& data, Collective& ranks) = 0;
  // Appends one row per example to `out`; fills the summary's counts. models[0] is --model, the
  // others an ensemble's (PredictOptions::ensemble; the same config but for "decode").
  virtual Status Predict(const PredictOptions& o, std::span<const ModelDir> models,
                         const std::vector<Example>& examples, PredictionsWriter* out, PredictSummary* summary) = 0;
};

std::unique_ptr<DriverModel> MakeDriverModel(ModelKind kind);

// The implementations (lm_train.cc + lm_predict.cc, mlp.cc).
std::unique_ptr<DriverModel> NewLmModel();
std::unique_ptr<DriverModel> NewMlpModel();

}  // namespace navidrive::driver
