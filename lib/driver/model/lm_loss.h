// Internal to lib/driver (includes libtorch): what the LM makes of a batch built with targets —
// the training loss and the log-probability of each row's target.
#pragma once

#include <vector>

#include "driver/model/batch.h"

namespace navidrive::driver {

// Summed NLL of the batch's target tokens (a scalar tensor, for backward).
torch::Tensor SumNll(DriverLM& model, const Batch& b);

// log p(target tokens) of each row under the raw model distribution (what the sampler's log-prob
// column sums).
std::vector<double> RowLogprobs(DriverLM& model, const Batch& b);

}  // namespace navidrive::driver
