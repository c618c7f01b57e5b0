// The transformer Driver as a DriverModel.
#include "driver/driver_model.h"
#include "driver/sample/lm_predict.h"
#include "driver/train/lm_train.h"

namespace navidrive::driver {

namespace {

class LmModel final : public DriverModel {
 public:
  PromptOptions TrainingPrompt(const TrainOptions& o) const override {
    PromptOptions p = o.prompt;
    p.image = o.model.image;
    return p;
  }
  Result<TrainSummary> Train(const TrainOptions& o, const TrainingSet& data, Collective& ranks) override {
    return TrainLm(o, data, ranks);
  }
  Status Predict(const PredictOptions& o, std::span<const ModelDir> models, const std::vector<Example>& examples,
                 PredictionsWriter* out, PredictSummary* summary) override {
    return PredictLm(o, models, examples, out, summary);
  }
};

}  // namespace

std::unique_ptr<DriverModel> NewLmModel() { return std::make_unique<LmModel>(); }

}  // namespace navidrive::driver
