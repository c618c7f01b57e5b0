#include "driver/summary_json.h"

#include <cmath>
#include <vector>

namespace navidrive::driver {

namespace {

// Timings and rates to the digits that mean something (the line is read by people and scripts).
double Rounded(double v, int decimals) {
  const double scale = std::pow(10.0, decimals);
  return std::round(v * scale) / scale;
}

Json LastOrNull(const std::vector<double>& values) { return values.empty() ? Json(nullptr) : Json(values.back()); }

}  // namespace

Json TrainSummaryJson(const TrainSummary& s) {
  return Json{{"steps", s.steps},
              {"tokens", s.tokens},
              {"seconds", Rounded(s.seconds, 2)},
              {"tokens_per_s", Rounded(s.tokens_per_s, 1)},
              {"parameters", s.parameters},
              {"final_loss", LastOrNull(s.step_losses)},
              {"val_loss", LastOrNull(s.val_losses)},
              {"truncated_prompts", s.truncated_prompts},
              {"longest_sequence", s.longest_sequence},
              {"reasoning_tokens", Rounded(s.reasoning_tokens, 1)},
              {"precision", s.precision},
              {"peak_rss_mb", s.peak_rss_mb}};
}

Json DistributedSummaryJson(const DistributedOptions& d, const TrainSummary& s) {
  return Json{{"world_size", d.world_size}, {"allreduce_seconds", Rounded(s.gradient_sum_seconds, 3)}};
}

Json PredictSummaryJson(const PredictSummary& s) {
  return Json{{"rows", s.rows},
              {"candidates", s.candidates},
              {"parse_failures", s.parse_failures},
              {"seconds", Rounded(s.seconds, 2)},
              {"trajectories_per_s", Rounded(s.trajectories_per_s, 2)},
              {"generated_tokens_per_s", Rounded(s.tokens_per_s, 1)},
              {"truncated_prompts", s.truncated_prompts},
              {"max_step_m", s.max_step_m},
              {"decoded_rows", s.decoded_rows},
              {"bound_hit_rows", s.bound_hit_rows},
              {"bound_redraws", s.bound_redraws}};
}

}  // namespace navidrive::driver
