// The JSON line driver-sft prints on stdout after train and predict (util/json.h). A value there
// is nothing to report for (no loss without steps, no validation loss without a validation set)
// is null, never a stand-in number.
#pragma once

#include "driver/options.h"
#include "util/json.h"

namespace navidrive::driver {

Json TrainSummaryJson(const TrainSummary& s);
Json DistributedSummaryJson(const DistributedOptions& d, const TrainSummary& s);  // world size, all-reduce time
Json PredictSummaryJson(const PredictSummary& s);

}  // namespace navidrive::driver
