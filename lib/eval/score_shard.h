// One predictions shard scored against its clips shard as eval-l2 scores it, without writing a
// report: for tools that want the numbers (driver-sft score). The rows are read, joined by token
// and excluded (each under a named reason) exactly as eval-l2 reads them.
#pragma once

#include <string>

#include "eval/inputs.h"
#include "eval/metrics.h"
#include "util/status.h"

namespace navidrive::eval {

struct ShardScoreOptions {
  Selection min_by = Selection::kMinAde;  // the min-of-K rule
  int k = 0;                              // first k candidates; 0: all
  double failure_threshold_m = 2.0;
};

struct ShardScore {
  int k = 0;                  // candidates per scored row (the K of min-of-K)
  Summary min_of_k;           // options.min_by's choice per clip (equals single when K = 1)
  Summary single;             // the first candidate
  Summary constant_velocity;  // the cv baseline on the same clips
  BadInputCounts bad;         // the prediction rows read, scored and excluded
};

Result<ShardScore> ScorePredictionShard(const std::string& clips_path, const std::string& predictions_path,
                                        const ShardScoreOptions& options = {});

}  // namespace navidrive::eval
