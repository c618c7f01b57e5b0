#include "eval/metrics.h"

#include <cmath>

#include <fmt/core.h>

namespace navidrive::eval {

Result<Selection> ParseMinRule(std::string_view text) {
  if (text == "ade") return Selection::kMinAde;
  if (text == "fde") return Selection::kMinFde;
  return Status::InvalidArgument("--min-by '{}': expected ade or fde", text);
}

std::string_view MinRuleName(Selection s) {
  switch (s) {
    case Selection::kMinAde: return "ade";
    case Selection::kMinFde: return "fde";
    case Selection::kSingle: return "single";
  }
  return "single";
}

std::string SelectionLabel(Selection s, int k) {
  if (s == Selection::kSingle || k <= 1) return "single";
  return fmt::format("{}_of_{}", s == Selection::kMinAde ? "min_ade" : "min_fde", k);
}

ClipScore ScoreClip(const double* gt, const double* cand, int k, Selection selection, int num_waypoints) {
  ClipScore best;
  best.num_waypoints = num_waypoints;
  double best_key = INFINITY;
  const int kk = selection == Selection::kSingle ? 1 : k;
  const int n = num_waypoints;
  std::array<double, kNumFuture> l2;
  l2.fill(NAN);
  for (int c = 0; c < kk; ++c) {
    const double* p = cand + static_cast<int64_t>(c) * kValuesPerCandidate;
    double sum = 0;
    for (int i = 0; i < n; ++i) {
      const double dx = p[2 * i] - gt[2 * i];
      const double dy = p[2 * i + 1] - gt[2 * i + 1];
      l2[i] = std::sqrt(dx * dx + dy * dy);
      sum += l2[i];
    }
    const double key = selection == Selection::kMinFde ? l2[n - 1] : sum;
    // Strict < keeps the first candidate on ties, as Python's min() does.
    if (c == 0 || key < best_key) {
      best_key = key;
      best.l2_m = l2;
      best.ade_m = n == kNumFuture ? sum / kNumFuture : NAN;
      best.fde_m = l2[kNumFuture - 1];
      best.selected = c;
    }
  }
  return best;
}

void ScoreClips(const double* gt, const double* cand, int64_t n, int k, Selection selection, ClipScore* out) {
  for (int64_t r = 0; r < n; ++r) {
    out[r] = ScoreClip(gt + r * kValuesPerCandidate, cand + r * k * kValuesPerCandidate, k, selection);
  }
}

bool TruthAtNominalTimes(const double* gt, const double* t, double* out) {
  double prev = 0;
  for (int i = 0; i < kNumFuture; ++i) {
    if (!std::isfinite(t[i]) || !(t[i] > prev)) return false;
    prev = t[i];
  }
  // knots: (0 s, origin), then the keyframes
  auto knot_t = [&](int j) { return j == 0 ? 0.0 : t[j - 1]; };
  auto knot_p = [&](int j, int axis) { return j == 0 ? 0.0 : gt[2 * (j - 1) + axis]; };
  int seg = 0;  // the segment [knot seg, knot seg + 1] in use; the last one also extrapolates
  for (int i = 0; i < kNumFuture; ++i) {
    const double nominal = kStepS * (i + 1);
    while (seg + 1 < kNumFuture && knot_t(seg + 1) < nominal) ++seg;
    const double t0 = knot_t(seg), t1 = knot_t(seg + 1), w = (nominal - t0) / (t1 - t0);
    for (int axis = 0; axis < 2; ++axis) {
      out[2 * i + axis] = knot_p(seg, axis) + w * (knot_p(seg + 1, axis) - knot_p(seg, axis));
    }
  }
  return true;
}

const MetricInfo& GetMetricInfo(int metric) {
  using T = MetricTable;
  static const MetricInfo kInfo[kNumMetrics] = {
      {"at_time.l2_1s", "L2 at 1 s (at-time, UniAD / paper convention)", "at_time", "l2_1s", T::kAtTime, "L2 (m) 1s"},
      {"at_time.l2_2s", "L2 at 2 s (at-time)", "at_time", "l2_2s", T::kAtTime, "2s"},
      {"at_time.l2_3s", "L2 at 3 s (at-time)", "at_time", "l2_3s", T::kAtTime, "3s"},
      {"at_time.l2_6s", "L2 at 6 s (at-time)", "at_time", "l2_6s", T::kLongHorizon, "L2 at 6 s (m)"},
      {"at_time.avg", "mean of at-time L2 at 1/2/3 s", "at_time", "", T::kAtTime, "Avg.", false, true},
      {"averaged.l2_1s", "L2 averaged over 0.5-1 s (ST-P3 / VAD convention)", "averaged", "l2_1s", T::kAveraged,
       "L2 (m) 1s"},
      {"averaged.l2_2s", "L2 averaged over 0.5-2 s", "averaged", "l2_2s", T::kAveraged, "2s"},
      {"averaged.l2_3s", "L2 averaged over 0.5-3 s", "averaged", "l2_3s", T::kAveraged, "3s"},
      {"averaged.avg", "mean of averaged L2 at 1/2/3 s", "averaged", "", T::kAveraged, "Avg.", false, true},
      {"ade", "ADE: mean L2 over 0.5-6 s", "", "ade", T::kLongHorizon, "ADE (m)"},
      {"fde", "FDE: L2 at 6 s", "", "fde", T::kLongHorizon, "FDE (m)"},
      {"failure_rate", "fraction of clips with L2 at 6 s > threshold", "", "failure_rate", T::kLongHorizon,
       "Failure rate (6 s > {threshold_m} m)", true},
      {"comfort_rate", "fraction of clips whose scored trajectory is comfortable (NAVSIM bounds)", "", "comfort_rate",
       T::kComfort, "Comfortable", true, true},
      {"progress", "progress along the ground-truth path, as a fraction of the truth's own", "", "progress",
       T::kComfort, "Progress", false, true},
  };
  return kInfo[metric];
}

MetricRow PerClipMetrics(const ClipScore& s, double failure_threshold_m) {
  MetricRow m{};
  double prefix[kNumFuture];
  double acc = 0;
  for (int i = 0; i < kNumFuture; ++i) {
    acc += s.l2_m[i];  // NaN past a 3 s planner's waypoints
    prefix[i] = acc / (i + 1);
  }
  for (int h = 0; h < kNumHorizons; ++h) m[kAtTime1s + h] = s.l2_m[kHorizonIndex[h]];
  m[kAtTimeAvg] = (m[kAtTime1s] + m[kAtTime2s] + m[kAtTime3s]) / 3.0;
  for (int h = 0; h < 3; ++h) m[kAveraged1s + h] = prefix[kHorizonIndex[h]];
  m[kAveragedAvg] = (m[kAveraged1s] + m[kAveraged2s] + m[kAveraged3s]) / 3.0;
  m[kAde] = s.ade_m;
  m[kFde] = s.fde_m;
  m[kFailure] = std::isnan(s.fde_m) ? NAN : s.fde_m > failure_threshold_m ? 1.0 : 0.0;
  m[kComfort] = s.comfortable;
  m[kProgress] = s.progress;
  return m;
}

Summary Summarize(const std::vector<MetricRow>& rows, const std::vector<int64_t>* subset) {
  Summary s;
  auto add = [&](const MetricRow& r) {
    for (int j = 0; j < kNumMetrics; ++j) s.mean[j] += r[j];
    ++s.n;
  };
  if (subset) {
    for (int64_t i : *subset) add(rows[i]);
  } else {
    for (const MetricRow& r : rows) add(r);
  }
  if (s.n > 0) {
    for (double& v : s.mean) v /= static_cast<double>(s.n);
  }
  return s;
}

}  // namespace navidrive::eval
