// The Driver LM's training (lm_train.cc), behind its DriverModel (lm.cc).
#pragma once

#include "driver/data/dataset.h"
#include "driver/options.h"
#include "driver/train/collective.h"
#include "util/status.h"

namespace navidrive::driver {

// Tokenizer (trained, resumed or --init's), config.json, then the epochs with checkpoints; each
// rank of `ranks` takes its part of every optimizer step.
Result<TrainSummary> TrainLm(const TrainOptions& o, const TrainingSet& data, Collective& ranks);

}  // namespace navidrive::driver
