// The scoring step of eval-l2: shards in, report model out (internal/report_model.h).
#include <algorithm>
#include <cmath>
#include <utility>

#include "eval/baselines.h"
#include "eval/comfort.h"
#include "eval/internal/report_model.h"
#include "util/logging.h"

namespace navidrive::eval {

const double* Entry::Trajectory(int64_t i, const std::vector<PredictionSet>& sets) const {
  if (pred_set < 0) return baseline_xy.data() + i * kValuesPerCandidate;
  return sets[pred_set].candidates(pred_rows[i]) + static_cast<int64_t>(scores[i].selected) * kValuesPerCandidate;
}

namespace {

// The scored trajectory's comfort and its progress along `gt` (eval/comfort.h).
ClipScore WithQuality(ClipScore s, const double* traj, const double* gt, ComfortTerms* terms = nullptr) {
  const ComfortTerms t = Comfort(traj, s.num_waypoints);
  s.comfortable = t.comfortable ? 1.0 : 0.0;
  s.progress = Progress(traj, gt, s.num_waypoints);
  if (terms) *terms = t;
  return s;
}

void AddScoredRow(Entry& e, int64_t clip_row, int64_t pred_row, const ClipScore& l2, const double* traj,
                  const ClipTable& clips, const std::vector<uint16_t>& gt_collision, double threshold) {
  e.index_of_clip[clip_row] = static_cast<int64_t>(e.clip_rows.size());
  e.clip_rows.push_back(clip_row);
  if (pred_row >= 0) e.pred_rows.push_back(pred_row);
  ComfortTerms terms;
  const ClipScore s = WithQuality(l2, traj, clips.gt(clip_row), &terms);
  e.comfort.push_back(terms);
  e.scores.push_back(s);
  e.metrics.push_back(PerClipMetrics(s, threshold));
  if (!clips.has_agents) return;
  const int64_t a0 = clips.agent_offsets[clip_row], a1 = clips.agent_offsets[clip_row + 1];
  const uint16_t mask = CollisionMask(traj, clips.agents.data() + a0, a1 - a0);
  e.collision.push_back(mask);
  AddCollision(mask, gt_collision[clip_row], &e.collision_summary, s.num_waypoints);
}

// One sample's share of UniAD's masked at-time rule (Entry::uniad_at_time_sum): the errors at
// 1 / 2 / 3 s of the steps it holds.
void AddUniadSample(const ClipScore& s, int held, Entry& e) {
  for (int h = 0; h < 3; ++h) {
    if (kHorizonIndex[h] < std::min(held, s.num_waypoints)) e.uniad_at_time_sum[h] += s.l2_m[kHorizonIndex[h]];
  }
  ++e.uniad_n;
}

// The samples a model entry did not score for want of 3 s of future, under UniAD's rule.
void AddShortSamples(const PredictionSet& set, Selection rule, const ClipTable& clips, Entry& e) {
  for (size_t i = 0; i < set.short_clip_row.size(); ++i) {
    const int64_t row = set.short_clip_row[i];
    const int held = std::min<int>(clips.future_held[row], set.num_waypoints);
    ClipScore s;
    s.num_waypoints = 0;
    if (held > 0) {
      s = ScoreClip(clips.gt(row), set.xy.data() + set.short_offsets[i] * kValuesPerCandidate,
                    set.short_num_candidates[i], rule, held);
    }
    AddUniadSample(s, held, e);
  }
}

// Each clip's ground-truth collisions, the steps every entry's collision rate masks out.
std::vector<uint16_t> GtCollisions(const ClipTable& clips) {
  std::vector<uint16_t> gt_collision(clips.num_rows, 0);
  if (!clips.has_agents) return gt_collision;
  for (int64_t r = 0; r < clips.num_rows; ++r) {
    if (!clips.gt_ok[r]) continue;
    const int64_t a0 = clips.agent_offsets[r], a1 = clips.agent_offsets[r + 1];
    gt_collision[r] = CollisionMask(clips.gt(r), clips.agents.data() + a0, a1 - a0);
  }
  return gt_collision;
}

// Why a baseline cannot score clips row r, or nullptr when it can.
const char* BaselineExclusion(const ClipTable& clips, int64_t r) {
  if (!clips.gt_ok[r]) return "gt_non_finite";
  if (!clips.FutureOk(r)) return "short_future";
  if (!clips.ego_ok[r]) {
    const bool finite = std::isfinite(clips.speed_mps[r]) && std::isfinite(clips.accel_x_mps2[r]) &&
                        std::isfinite(clips.yaw_rate_rps[r]);
    return finite ? "ego_state_implausible" : "ego_state_non_finite";
  }
  return nullptr;
}

void BaselineTrajectory(Baseline b, const ClipTable& clips, int64_t r, double* traj) {
  if (b == Baseline::kConstantVelocity) {
    ConstantVelocity(clips.speed_mps[r], traj);
  } else {
    ConstantAccelYawRate(clips.speed_mps[r], clips.accel_x_mps2[r], clips.yaw_rate_rps[r], traj);
  }
}

std::vector<Interval> MeanCI(const std::vector<MetricRow>& rows, int resamples, uint64_t seed) {
  return BootstrapMeanCI(rows.empty() ? nullptr : rows[0].data(), static_cast<int64_t>(rows.size()), kNumMetrics,
                         resamples, seed);
}

template <typename KeyOf>
Breakdown GroupBy(const Entry& e, KeyOf key_of, int resamples, uint64_t seed) {
  Breakdown groups;
  for (int64_t i = 0; i < static_cast<int64_t>(e.clip_rows.size()); ++i) {
    groups[key_of(e.clip_rows[i])].members.push_back(i);
  }
  for (auto& [key, g] : groups) {
    g.summary = Summarize(e.metrics, &g.members);
    std::vector<MetricRow> rows;
    rows.reserve(g.members.size());
    for (int64_t i : g.members) rows.push_back(e.metrics[i]);
    g.ci = MeanCI(rows, resamples, seed);
  }
  return groups;
}

// Summaries, intervals and breakdowns of entry i (its index gives its seeds).
void SummarizeEntry(Entry& e, size_t i, const ReportInputs& in, const EvalOptions& o) {
  e.summary = Summarize(e.metrics);
  e.ci = MeanCI(e.metrics, o.bootstrap_resamples, o.seed + i);
  if (e.summary.n == 0) log::Warn("{}: no clip scored; its numbers are null", e.name);
  e.nominal_summary = Summarize(e.nominal_metrics);
  e.nominal_ci = MeanCI(e.nominal_metrics, o.bootstrap_resamples, o.seed + 5000 + i);
  if (!in.commands.empty()) {
    auto command_of = [&](int64_t row) {
      auto it = in.commands.find(in.clips.tokens[row]);
      return it == in.commands.end() ? std::string("(no command)") : it->second;
    };
    e.per_command = GroupBy(e, command_of, o.bootstrap_resamples, o.seed + 3000 + i);
  }
  auto scene_of = [&](int64_t row) { return in.clips.scene_names[row]; };
  e.per_scene = GroupBy(e, scene_of, o.bootstrap_resamples, o.seed + 4000 + i);
}

// Entries a and b on their common clips, one paired bootstrap per metric; seed_offset tells the
// pairs of one table apart.
PairRow Pair(const std::vector<Entry>& entries, size_t a, size_t b, const std::vector<PairedMetric>& metrics,
             uint64_t seed_offset, const EvalOptions& o) {
  const Entry& A = entries[a];
  const Entry& B = entries[b];
  std::vector<std::vector<double>> values_a(metrics.size()), values_b(metrics.size());
  for (size_t i = 0; i < A.clip_rows.size(); ++i) {
    auto it = B.index_of_clip.find(A.clip_rows[i]);
    if (it == B.index_of_clip.end()) continue;
    for (size_t m = 0; m < metrics.size(); ++m) {
      values_a[m].push_back(A.metrics[i][metrics[m].metric]);
      values_b[m].push_back(B.metrics[it->second][metrics[m].metric]);
    }
  }
  PairRow row{a, b, {}};
  for (size_t m = 0; m < metrics.size(); ++m) {
    row.diffs.push_back(PairedBootstrap(values_a[m], values_b[m], o.bootstrap_resamples,
                                        o.seed + metrics[m].seed_base + seed_offset));
  }
  return row;
}

PairTable PairAll(const std::vector<Entry>& entries, const std::vector<size_t>& members,
                  std::vector<PairedMetric> metrics, const EvalOptions& o) {
  PairTable table;
  table.metrics = std::move(metrics);
  for (size_t x = 0; x < members.size(); ++x) {
    for (size_t y = x + 1; y < members.size(); ++y) {
      table.rows.push_back(Pair(entries, members[x], members[y], table.metrics, x * 97 + y, o));
    }
  }
  return table;
}

// A short_future sample of a baseline under UniAD's rule.
void AddShortBaselineSample(Baseline b, const ClipTable& clips, int64_t r, Entry& e) {
  double traj[kValuesPerCandidate];
  BaselineTrajectory(b, clips, r, traj);
  const int held = clips.future_held[r];
  ClipScore s;
  s.num_waypoints = 0;
  if (held > 0) s = ScoreClip(clips.gt(r), traj, 1, Selection::kSingle, held);
  AddUniadSample(s, held, e);
}

std::vector<size_t> OneTrajectoryEntries(const std::vector<Entry>& entries) {
  std::vector<size_t> out;
  for (size_t i = 0; i < entries.size(); ++i) {
    if (entries[i].one_trajectory) out.push_back(i);
  }
  return out;
}

// The share of clips whose ground truth itself is comfortable: the reference for the entries'.
TruthComfort TruthComfortOf(const ClipTable& clips) {
  TruthComfort t;
  for (int64_t r = 0; r < clips.num_rows; ++r) {
    if (!clips.gt_ok[r] || !clips.FutureOk(r)) continue;
    ++t.clips;
    t.comfortable += Comfort(clips.gt(r), clips.horizon_waypoints).comfortable;
  }
  return t;
}

KeyframeTiming MeasureKeyframeTiming(const ClipTable& clips) {
  KeyframeTiming t;
  if (!clips.has_keyframe_times) return t;
  t.computed = true;
  for (int64_t r = 0; r < clips.num_rows; ++r) {
    if (!clips.nominal_ok[r]) continue;
    ++t.clips;
    for (int h = 0; h < 3; ++h) {
      const int i = kHorizonIndex[h];
      const double d = std::abs(clips.future_time_s[r * kNumFuture + i] - kStepS * (i + 1));
      t.mean_abs_offset_s[h] += d;
      t.max_abs_offset_s[h] = std::max(t.max_abs_offset_s[h], d);
    }
  }
  if (t.clips > 0) {
    for (double& v : t.mean_abs_offset_s) v /= static_cast<double>(t.clips);
  }
  t.clips_unusable = clips.num_rows - t.clips;
  if (t.clips_unusable > 0) {
    log::Warn("{} clips have keyframe times that are not finite and increasing (or no finite truth): left out of "
              "the nominal-time diagnostic", t.clips_unusable);
  }
  return t;
}

std::vector<Entry> ScoreEntries(const ReportInputs& in, const std::vector<uint16_t>& gt_collision,
                                const EvalOptions& o) {
  std::vector<Entry> entries;
  for (size_t p = 0; p < in.sets.size(); ++p) {
    std::vector<Selection> rules = {o.min_by};
    if (in.sets[p].k > 1) rules.push_back(Selection::kSingle);
    for (Selection rule : rules) {
      entries.push_back(
          ScoreModelEntry(in.sets[p], static_cast<int>(p), rule, in.clips, gt_collision, o.failure_threshold_m));
    }
  }
  std::vector<int64_t> all_rows(in.clips.num_rows);
  for (int64_t r = 0; r < in.clips.num_rows; ++r) all_rows[r] = r;
  for (Baseline b : o.baselines) {
    entries.push_back(ScoreBaselineEntry(b, all_rows, in.clips, gt_collision, o.failure_threshold_m));
  }
  return entries;
}

}  // namespace

Entry ScoreModelEntry(const PredictionSet& set, int set_index, Selection rule, const ClipTable& clips,
                      const std::vector<uint16_t>& gt_collision, double failure_threshold_m) {
  Entry e;
  e.pred_set = set_index;
  e.selection = rule;
  e.selection_label = SelectionLabel(rule, set.k);
  e.one_trajectory = rule == Selection::kSingle || set.k <= 1;
  e.name = rule == Selection::kSingle && set.k > 1 ? set.name + ".single" : set.name;
  e.source = set.path;
  for (int64_t i = 0; i < static_cast<int64_t>(set.clip_row.size()); ++i) {
    const int64_t row = set.clip_row[i];
    const ClipScore s = ScoreClip(clips.gt(row), set.candidates(i), set.num_candidates[i], rule, set.num_waypoints);
    const double* traj = set.candidates(i) + static_cast<int64_t>(s.selected) * kValuesPerCandidate;
    AddScoredRow(e, row, i, s, traj, clips, gt_collision, failure_threshold_m);
    if (clips.has_keyframe_times && clips.nominal_ok[row]) {
      const ClipScore sn =
          ScoreClip(clips.nominal_gt(row), set.candidates(i), set.num_candidates[i], rule, set.num_waypoints);
      const double* traj_n = set.candidates(i) + static_cast<int64_t>(sn.selected) * kValuesPerCandidate;
      e.nominal_metrics.push_back(PerClipMetrics(WithQuality(sn, traj_n, clips.nominal_gt(row)), failure_threshold_m));
    }
    if (clips.keyframe_protocol) AddUniadSample(s, clips.future_held[row], e);
  }
  if (clips.keyframe_protocol) AddShortSamples(set, rule, clips, e);
  return e;
}

Entry ScoreBaselineEntry(Baseline b, const std::vector<int64_t>& clip_rows, const ClipTable& clips,
                         const std::vector<uint16_t>& gt_collision, double failure_threshold_m) {
  Entry e;
  e.is_baseline = true;
  e.name = std::string(BaselineName(b));
  e.selection = Selection::kSingle;
  e.selection_label = SelectionLabel(Selection::kSingle, 1);
  e.source = std::string(BaselineDescription(b));
  double traj[kValuesPerCandidate];
  for (int64_t r : clip_rows) {
    if (const char* why = BaselineExclusion(clips, r)) {
      ++e.excluded[why];
      if (std::string_view(why) == "short_future" && clips.ego_ok[r]) AddShortBaselineSample(b, clips, r, e);
      continue;
    }
    BaselineTrajectory(b, clips, r, traj);
    e.baseline_xy.insert(e.baseline_xy.end(), traj, traj + kValuesPerCandidate);
    const int waypoints = clips.horizon_waypoints;
    AddScoredRow(e, r, -1, ScoreClip(clips.gt(r), traj, 1, Selection::kSingle, waypoints), traj, clips, gt_collision,
                 failure_threshold_m);
    if (clips.keyframe_protocol) AddUniadSample(e.scores.back(), clips.future_held[r], e);
    if (clips.has_keyframe_times && clips.nominal_ok[r]) {
      const ClipScore sn = ScoreClip(clips.nominal_gt(r), traj, 1, Selection::kSingle, waypoints);
      e.nominal_metrics.push_back(PerClipMetrics(WithQuality(sn, traj, clips.nominal_gt(r)), failure_threshold_m));
    }
  }
  for (const auto& [reason, n] : e.excluded) {
    if (reason != "short_future") log::Warn("baseline {}: excluded {} clips: {}", e.name, n, reason);
  }
  return e;
}

ReportModel ScoreReport(ReportInputs inputs, const EvalOptions& o) {
  ReportModel m;
  m.inputs = std::move(inputs);
  const ClipTable& clips = m.inputs.clips;
  for (uint8_t ok : clips.gt_ok) m.gt_non_finite += !ok;
  if (m.gt_non_finite) log::Warn("{} clips have non-finite ground truth: excluded from every entry", m.gt_non_finite);
  m.gt_collision = GtCollisions(clips);
  m.entries = ScoreEntries(m.inputs, m.gt_collision, o);
  for (size_t i = 0; i < m.entries.size(); ++i) {
    SummarizeEntry(m.entries[i], i, m.inputs, o);
    if (m.entries[i].is_headline()) m.headline.push_back(i);
  }
  m.keyframe_timing = MeasureKeyframeTiming(clips);
  // The seed bases are the ones the headline pairs always had; the one-trajectory pairs have their own.
  m.pairs = PairAll(m.entries, m.headline, {{kAtTimeAvg, 1000}, {kAde, 2000}}, o);
  m.single_pairs = PairAll(m.entries, OneTrajectoryEntries(m.entries), {{kAveragedAvg, 6000}, {kAtTimeAvg, 7000}}, o);
  m.sanity = CheckSanity(m.entries);
  for (const SanityRow& row : m.sanity.rows) {
    if (row.verdict == SanityVerdict::kWorseThanCv) log::Warn("{}", SanityWarning(m, row));
  }
  if (!m.sanity.cv_entry && !m.sanity.rows.empty()) {
    log::Info("no sanity check against constant velocity: cv is not among the baselines (--baseline)");
  }
  m.truth_comfort = TruthComfortOf(clips);
  m.coverage_notes = CoverageNotes(m);
  for (const std::string& note : m.coverage_notes) log::Warn("{}", note);
  return m;
}

}  // namespace navidrive::eval
