// The Driver LM's prediction (lm_predict.cc), behind its DriverModel (lm.cc).
#pragma once

#include <span>
#include <vector>

#include "driver/data/dataset.h"
#include "driver/model/model_dir.h"
#include "driver/options.h"
#include "driver/sample/predictions_writer.h"
#include "util/status.h"

namespace navidrive::driver {

// Grammar-constrained sampling of K (or --samples) rows per clip, then the candidates written.
Status PredictLm(const PredictOptions& o, std::span<const ModelDir> models, const std::vector<Example>& examples,
                 PredictionsWriter* out, PredictSummary* summary);

}  // namespace navidrive::driver
