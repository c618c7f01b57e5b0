#include "eval/score_shard.h"

#include <filesystem>

#include "eval/baselines.h"
#include "eval/internal/report_model.h"

namespace navidrive::eval {

Result<ShardScore> ScorePredictionShard(const std::string& clips_path, const std::string& predictions_path,
                                        const ShardScoreOptions& o) {
  if (o.min_by == Selection::kSingle) return Status::InvalidArgument("min-of-K rule must be ade or fde");
  NAVI_ASSIGN_OR_RETURN(const ClipTable clips, LoadClips(clips_path));
  LoadPredictionOptions lo;
  lo.k = o.k;
  const std::string name = std::filesystem::path(predictions_path).stem().string();
  NAVI_ASSIGN_OR_RETURN(const PredictionSet set, LoadPredictions(predictions_path, name, clips, lo));
  // A shard score has no collision rate: the entries' collision bits, unmasked here, go unused.
  const std::vector<uint16_t> no_collisions(clips.num_rows, 0);
  auto summary_of = [&](Selection rule) {
    return Summarize(ScoreModelEntry(set, 0, rule, clips, no_collisions, o.failure_threshold_m).metrics);
  };
  ShardScore score;
  score.k = set.k;
  score.min_of_k = summary_of(o.min_by);
  score.single = summary_of(Selection::kSingle);
  score.constant_velocity = Summarize(
      ScoreBaselineEntry(Baseline::kConstantVelocity, set.clip_row, clips, no_collisions, o.failure_threshold_m)
          .metrics);
  score.bad = set.bad;
  return score;
}

}  // namespace navidrive::eval
