#include "driver/sample/candidates.h"

#include <array>

#include "action/kinematics.h"
#include "driver/data/grammar.h"

namespace navidrive::driver {

namespace {

int SecondDecimals(Target target) { return target == Target::kActions ? 3 : 2; }

}  // namespace

ClipCandidates ParseRows(const DecodeRow* rows, int count, const Tokenizer& tok, Target target, bool keep_text) {
  ClipCandidates out;
  for (int k = 0; k < count; ++k) {
    const DecodeRow& row = rows[k];
    std::string text = tok.Decode(row.ids);
    auto pairs = ParsePairs(text, 2, SecondDecimals(target));
    if (pairs && row.done) {
      out.parsed.push_back(*pairs);
    } else {
      ++out.failures;  // counted; with --samples it drops out of the consensus
    }
    if (keep_text) out.texts.push_back(std::move(text)), out.logprobs.push_back(row.logprob);
    out.bound_hits += row.bound_redraws > 0 ? 1 : 0;
    out.bound_redraws += row.bound_redraws;
  }
  return out;
}

namespace {

std::vector<Pairs> Chosen(const std::vector<Pairs>& samples, int k, Selection select, Target target, double speed_mps) {
  if (select == Selection::kClusters) return ConsensusCandidates(samples, k);
  if (target == Target::kActions) {
    return RiskCandidates(samples, k, [speed_mps](const Pairs& a) { return ActionsToWaypoints(a, speed_mps); });
  }
  return RiskCandidates(samples, k);
}

}  // namespace

std::vector<Pairs> SelectCandidates(const std::vector<Pairs>& samples, int k, Selection select, Target target,
                                    double speed_mps, double max_step_m) {
  std::vector<Pairs> chosen = Chosen(samples, k, select, target, speed_mps);
  if (max_step_m <= 0) return chosen;
  const StepBound bound(max_step_m, target);
  for (Pairs& c : chosen) {
    const auto on_grid = ParsePairs(CandidateText(c, target), 2, SecondDecimals(target));
    if (on_grid) c = bound.Clamp(*on_grid, speed_mps);
  }
  return chosen;
}

std::string CandidateText(const Pairs& c, Target target) {
  if (target == Target::kActions) return FormatActionTarget(c.data());
  double wp[3 * kNumFuture] = {};
  for (int i = 0; i < kNumFuture; ++i) wp[3 * i] = c[2 * i], wp[3 * i + 1] = c[2 * i + 1];
  return FormatWaypointTarget(wp);
}

Pairs ActionsToWaypoints(const Pairs& actions, double speed_mps) {
  std::array<action::Control, kNumFuture> controls;
  for (int i = 0; i < kNumFuture; ++i) controls[i] = {actions[2 * i], actions[2 * i + 1]};
  Pairs xy{};
  action::IntegrateXy({0, 0, 0, speed_mps}, controls, action::kDtS, xy.data());
  return xy;
}

Pairs CandidateWaypoints(const Pairs& parsed, Target target, double speed_mps) {
  return target == Target::kActions ? ActionsToWaypoints(parsed, speed_mps) : parsed;
}

}  // namespace navidrive::driver
