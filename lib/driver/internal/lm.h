// Internal to lib/driver: the Driver LM's two halves, behind its DriverModel (lm.cc).
#pragma once

#include "driver/internal/driver_model.h"

namespace navidrive::driver {

// Tokenizer (trained, resumed or --init's), config.json, then the epochs with checkpoints; each
// rank of `ranks` takes its part of every optimizer step.
Result<TrainSummary> TrainLm(const TrainOptions& o, const TrainingSet& data, Collective& ranks);

// Grammar-constrained sampling of K (or --samples) rows per clip, then the candidates written.
Status PredictLm(const PredictOptions& o, std::span<const ModelDir> models, const std::vector<Example>& examples,
                 PredictionsWriter* out, PredictSummary* summary);

}  // namespace navidrive::driver
