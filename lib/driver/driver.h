// driver-sft's library entry points: train the Driver (a decoder-only transformer over the
// prompt tokens, or the ego-MLP baseline) and sample K trajectories from it. Torch stays behind
// this header (the units under model/, train/ and sample/), so tools and tests that include it
// compile without libtorch. The options and summaries they take are in options.h.
//
// A model directory holds: config.json (model + prompt options + tokenizer hash), tokenizer.json,
// model.pt (final weights), checkpoints/epoch-N.pt (weights + optimizer, one per epoch),
// metrics.csv (one row per optimizer step and per epoch's validation) and the same rows as a
// TensorBoard event file, events.out.tfevents.<start time>.driver-sft (train/tfevents.h).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "driver/options.h"
#include "driver/train/collective_launch.h"  // torch-free: the launcher's environment
#include "util/status.h"

namespace navidrive::driver {

Result<TrainSummary> Train(const TrainOptions& options);
Result<PredictSummary> Predict(const PredictOptions& options);

}  // namespace navidrive::driver
