// The report model: everything eval-l2 scored, before any of it is written. The scoring step
// (ScoreReport) builds it; the writers (report_writers.h) only read it, so a new output is a new
// writer and a new number is one field here.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "eval/bootstrap.h"
#include "eval/collision.h"
#include "eval/comfort.h"
#include "eval/inputs.h"
#include "eval/metrics.h"
#include "eval/report.h"
#include "util/status.h"

namespace navidrive::eval {

// The shards eval-l2 reads, joined by token.
struct ReportInputs {
  ClipTable clips;
  std::vector<PredictionSet> sets;  // one per --predictions, in order
  std::unordered_map<std::string, std::string> commands;  // token -> command (empty without --commands)
  std::unordered_map<std::string, std::string> reasons;   // token -> Navigator text
};

// One group of a breakdown (a command, a scene): indices into its entry's scored clips.
struct GroupSummary {
  std::vector<int64_t> members;
  Summary summary;
  std::vector<Interval> ci;
};
using Breakdown = std::map<std::string, GroupSummary>;  // sorted by key, as the report lists them

// One scored model entry: a prediction shard under one selection rule, or a baseline.
struct Entry {
  std::string name;
  bool is_baseline = false;
  // One trajectory per clip: a baseline, a shard's ".single", the only entry of a K = 1 shard.
  bool one_trajectory = true;
  Selection selection = Selection::kSingle;  // the rule it was scored with
  std::string selection_label;               // "min_ade_of_6", "single", ...
  std::string source;                        // file or baseline description
  int pred_set = -1;                         // models: index into ReportInputs::sets
  std::vector<int64_t> clip_rows;            // per scored clip: its clips row
  std::vector<int64_t> pred_rows;            // models: its row in the prediction set
  std::vector<ClipScore> scores;
  std::vector<MetricRow> metrics;
  std::vector<uint16_t> collision;   // per scored clip (when the clips have agents)
  std::vector<ComfortTerms> comfort;  // per scored clip: the scored trajectory's extremes
  std::vector<double> baseline_xy;   // baselines: n x 24
  CollisionSummary collision_summary;
  std::map<std::string, int64_t> excluded;  // baselines: reason -> clips
  Summary summary;
  std::vector<Interval> ci;
  // Against the truth re-timed to the nominal times, where the clips have keyframe times.
  std::vector<MetricRow> nominal_metrics;
  Summary nominal_summary;
  std::vector<Interval> nominal_ci;
  Breakdown per_command;  // only with a commands shard
  Breakdown per_scene;
  // Keyframe-protocol clips: the at-time L2 at 1 / 2 / 3 s as UniAD's code computes it. Every
  // sample counts (short_future ones too, scored on the keyframes they hold), and a step a sample
  // does not hold adds zero error: its planning metric multiplies the error by the mask and
  // divides by all samples.
  std::array<double, 3> uniad_at_time_sum{};
  int64_t uniad_n = 0;
  std::unordered_map<int64_t, int64_t> index_of_clip;  // clips row -> index into clip_rows

  // The headline entries are the ones compared: every baseline and each shard's min-of-K (a
  // K = 1 shard's only entry included), never a shard's ".single" companion.
  bool is_headline() const { return is_baseline || selection != Selection::kSingle; }
  // The scored trajectory of scored clip i (24 values).
  const double* Trajectory(int64_t i, const std::vector<PredictionSet>& sets) const;
};

// A metric a paired table compares, with the base of its bootstrap seeds (seed + base + pair).
struct PairedMetric {
  Metric metric = kAtTimeAvg;
  uint64_t seed_base = 0;
};

// A paired bootstrap of two entries on their common clips, one comparison per compared metric.
struct PairRow {
  size_t a = 0, b = 0;  // indices into ReportModel::entries
  std::vector<PairedComparison> diffs;  // in PairTable::metrics order
};

// Every pair of a set of entries, compared on the same metrics.
struct PairTable {
  std::vector<PairedMetric> metrics;
  std::vector<PairRow> rows;
};

// How many of the clips' ground truths are comfortable (eval/comfort.h).
struct TruthComfort {
  int64_t clips = 0, comfortable = 0;
  double rate() const { return clips ? static_cast<double>(comfortable) / clips : NAN; }
};

// How far the clips' keyframes are from their nominal times at 1, 2 and 3 s.
struct KeyframeTiming {
  bool computed = false;  // false: the clips have no keyframe_time_s column
  int64_t clips = 0;      // with usable times (and a finite truth)
  int64_t clips_unusable = 0;
  std::array<double, 3> mean_abs_offset_s{};
  std::array<double, 3> max_abs_offset_s{};
};

// The sanity verdict: each model entry against the simplest floor, constant velocity, on the
// headline at-time Avg. (mean of L2 at 1/2/3 s). A model that loses to cv is almost always broken
// (untrained, a frame mix-up), and a reader skimming the tables should not have to notice it.
enum class SanityVerdict : uint8_t { kOk, kWorseThanCv, kNotChecked };
std::string_view SanityVerdictName(SanityVerdict v);  // "ok" | "worse_than_cv" | "not_checked"

struct SanityRow {
  size_t entry = 0;  // index into ReportModel::entries (a model entry)
  SanityVerdict verdict = SanityVerdict::kNotChecked;
  std::string why_not_checked;  // for kNotChecked
  // The two at-time Avg. compared, over the clips both scored (each entry's own mean when they
  // scored the same clips).
  int64_t common_n = 0;
  double model_avg_m = 0, cv_avg_m = 0;
};
struct SanityCheck {
  std::optional<size_t> cv_entry;  // none: cv is not among the baselines
  std::vector<SanityRow> rows;     // one per model entry, in entry order
};
SanityCheck CheckSanity(const std::vector<Entry>& entries);

struct ReportModel {
  ReportInputs inputs;
  int64_t gt_non_finite = 0;           // clips excluded from every entry
  std::vector<uint16_t> gt_collision;  // per clips row (zeros without agents)
  std::vector<Entry> entries;          // models in --predictions order, then the baselines
  std::vector<size_t> headline;        // indices of the headline entries, in order
  PairTable pairs;                     // every pair of headline entries: at-time Avg., ADE
  // Every pair of one-trajectory entries: averaged Avg. (their headline figure), at-time Avg.
  PairTable single_pairs;
  KeyframeTiming keyframe_timing;
  SanityCheck sanity;
  TruthComfort truth_comfort;
  // What the tables cannot show by themselves (report_coverage.cc): a 3 s planner's missing
  // horizons, entries scored on under 90 % of the clips, entries scored on different clips.
  std::vector<std::string> coverage_notes;
};

std::vector<std::string> CoverageNotes(const ReportModel& model);
// An error when two or more headline entries scored clips and no clip is common to all of them.
Status CheckCommonClips(const ReportModel& model);

// The warning line of a row whose verdict is kWorseThanCv (plain text, `code` marks code), as
// report.md, index.html, stderr and the terminal summary show it.
std::string SanityWarning(const ReportModel& model, const SanityRow& row);

// Scores every entry (summaries, intervals, breakdowns, collisions), pairs the headline entries
// and the one-trajectory entries, and measures the keyframe timing. Seeds derive from
// options.seed as eval-l2 always has.
ReportModel ScoreReport(ReportInputs inputs, const EvalOptions& options);

// The scoring of one prediction set under one rule, without collisions or intervals: what
// ScorePredictionShard (score_shard.h) shares with the report.
Entry ScoreModelEntry(const PredictionSet& set, int set_index, Selection rule, const ClipTable& clips,
                      const std::vector<uint16_t>& gt_collision, double failure_threshold_m);
Entry ScoreBaselineEntry(Baseline baseline, const std::vector<int64_t>& clip_rows, const ClipTable& clips,
                         const std::vector<uint16_t>& gt_collision, double failure_threshold_m);

}  // namespace navidrive::eval
