#include "driver/data/score.h"

#include <nlohmann/json.hpp>

#include "eval/score_shard.h"
#include "util/file.h"
#include "util/logging.h"

namespace navidrive::driver {

using nlohmann::ordered_json;

Status ScoreOptions::Check() const {
  if (clips_path.empty()) return Status::InvalidArgument("--clips is required");
  if (predictions_path.empty()) return Status::InvalidArgument("--predictions is required");
  return Status::Ok();
}

namespace {

// Every L2 metric but the failure rate, laid out as driver-sft score always has: the metrics.json
// groups, with each group's "avg" beside it as <group>_avg (comfort and progress are eval-l2's).
ordered_json SummaryJson(const eval::Summary& s, const char* selection) {
  ordered_json j;
  j["selection"] = selection;
  for (int m = 0; m < eval::kNumMetrics; ++m) {
    if (m == eval::kFailure || m == eval::kComfort || m == eval::kProgress) continue;
    const eval::MetricInfo& info = eval::GetMetricInfo(m);
    const ordered_json v = s.n ? ordered_json(s.mean[m]) : ordered_json(nullptr);
    if (info.json_group.empty()) {
      j[std::string(info.json_name)] = v;
    } else if (info.json_name.empty()) {
      j[std::string(info.json_group) + "_avg"] = v;
    } else {
      j[std::string(info.json_group)][std::string(info.json_name)] = v;
    }
  }
  j["n"] = s.n;
  return j;
}

int64_t Excluded(const eval::BadInputCounts& bad, const char* reason) {
  auto it = bad.excluded.find(reason);
  return it == bad.excluded.end() ? 0 : it->second;
}

}  // namespace

Result<std::string> ScorePredictions(const ScoreOptions& options) {
  NAVI_RETURN_IF_ERROR(options.Check());
  NAVI_ASSIGN_OR_RETURN(const eval::ShardScore score,
                   eval::ScorePredictionShard(options.clips_path, options.predictions_path));
  const eval::BadInputCounts& bad = score.bad;
  const int64_t missing = Excluded(bad, "token_not_in_clips");
  const int64_t no_candidates = Excluded(bad, "null_row") + Excluded(bad, "no_candidates");
  if (missing > 0) log::Warn("{} prediction rows have tokens not in {}", missing, options.clips_path);
  if (no_candidates > 0) log::Warn("{} prediction rows have no candidates (not scored)", no_candidates);
  for (const auto& [reason, n] : bad.excluded) log::Info("excluded {} prediction rows: {}", n, reason);
  ordered_json j;
  j["predictions"] = options.predictions_path;
  j["rows"] = bad.rows_total;
  j["rows_without_candidates"] = no_candidates;
  j["rows_not_in_clips"] = missing;
  j["single"] = SummaryJson(score.single, "single");
  j["min_of_k"] = SummaryJson(score.min_of_k, "min_ade_of_k");
  j["min_of_k"]["k"] = score.k;
  j["constant_velocity"] = SummaryJson(score.constant_velocity, "single");
  const std::string text = j.dump(2) + "\n";
  if (!options.out_path.empty()) NAVI_RETURN_IF_ERROR(WriteFileAtomic(options.out_path, text));
  return text;
}

}  // namespace navidrive::driver
