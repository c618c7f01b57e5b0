// Open-loop L2 of a predictions shard against its clips shard, both conventions ("at time":
// error at 1/2/3/6 s, UniAD; "averaged": mean error up to t, ST-P3), for the first candidate
// ("single") and the min-ADE-of-K oracle choice, next to the constant-velocity baseline.
// driver-sft's quick check, scored by eval's own code (eval/score_shard.h); eval-l2 writes the
// full report.
#pragma once

#include <string>

#include "util/status.h"

namespace navidrive::driver {

struct ScoreOptions {
  std::string clips_path;
  std::string predictions_path;
  std::string out_path;  // JSON; "" prints only
  Status Check() const;
};

// Returns the JSON text; rows of the predictions shard are joined to clips by token.
Result<std::string> ScorePredictions(const ScoreOptions& options);

}  // namespace navidrive::driver
