// metrics.json and report.json, through nlohmann's ordered_json so the keys keep their order.
#include <filesystem>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "eval/internal/report_text.h"
#include "eval/internal/report_writers.h"
#include "util/file.h"
#include "util/hash.h"
#include "util/version.h"

namespace navidrive::eval {

namespace {

namespace fs = std::filesystem;
using nlohmann::ordered_json;

ordered_json MeanOrNull(const Summary& s, int m) { return s.n ? Num(s.mean[m]) : ordered_json(nullptr); }

ordered_json SummaryJson(const Summary& s, const std::vector<Interval>* ci) {
  ordered_json j;
  j["n"] = s.n;
  for (int m = 0; m < kNumMetrics; ++m) {
    const MetricInfo& info = GetMetricInfo(m);
    ordered_json v;
    v["value"] = MeanOrNull(s, m);
    if (ci && s.n) v["ci95"] = {Num((*ci)[m].lo), Num((*ci)[m].hi)};
    v["label"] = info.label;
    j[std::string(info.key)] = v;
  }
  return j;
}

ordered_json CollisionJson(const CollisionSummary& c) {
  ordered_json j;
  j["clips"] = c.clips;
  ordered_json at, avg, masked;
  for (int h = 0; h < 3; ++h) {
    const int step = kHorizonIndex[h];
    const std::string key = "col_" + std::to_string(h + 1) + "s";
    at[key] = c.valid[step] ? Num(c.AtTime(step)) : ordered_json(nullptr);
    avg[key] = Num(c.Averaged(step));
    masked[key] = c.masked[step];
  }
  j["at_time"] = at;
  j["averaged"] = avg;
  j["gt_collides_masked_clips"] = masked;
  j["unit"] = "fraction of clips";
  return j;
}

ordered_json BreakdownJson(const Breakdown& groups) {
  ordered_json j = ordered_json::object();
  for (const auto& [key, g] : groups) j[key] = SummaryJson(g.summary, &g.ci);
  return j;
}

ordered_json PairedJson(const PairedComparison& c, std::string_view label) {
  auto when_any = [&](ordered_json v) { return c.n ? v : ordered_json(nullptr); };
  ordered_json j;
  j["label"] = std::string(label);
  j["n_common_clips"] = c.n;
  j["mean_a"] = when_any(Num(c.mean_a));
  j["mean_b"] = when_any(Num(c.mean_b));
  j["mean_diff_a_minus_b"] = when_any(Num(c.mean_diff));
  j["ci95"] = when_any(ordered_json{Num(c.ci.lo), Num(c.ci.hi)});
  j["p_value_two_sided"] = when_any(Num(c.p_value));
  return j;
}

// One object per pair: a, b, and per compared metric (by its key) the comparison.
ordered_json PairsJson(const ReportModel& model, const PairTable& pairs) {
  ordered_json paired = ordered_json::array();
  for (const PairRow& p : pairs.rows) {
    const Entry& a = model.entries[p.a];
    const Entry& b = model.entries[p.b];
    ordered_json j;
    j["a"] = {{"name", a.name}, {"selection", a.selection_label}};
    j["b"] = {{"name", b.name}, {"selection", b.selection_label}};
    for (size_t m = 0; m < pairs.metrics.size(); ++m) {
      const Metric metric = pairs.metrics[m].metric;
      j[std::string(GetMetricInfo(metric).key)] = PairedJson(p.diffs[m], PairedText(metric).json_label);
    }
    paired.push_back(j);
  }
  return paired;
}

ordered_json KeyframeTimingJson(const KeyframeTiming& t) {
  if (!t.computed) return "not computed: the clips shard has no keyframe_time_s column";
  ordered_json j;
  j["protocol"] = kNominalTimeProtocol;
  j["clips"] = t.clips;
  j["clips_unusable"] = t.clips_unusable;
  for (int h = 0; h < 3; ++h) {
    const std::string key = std::to_string(h + 1) + "s";
    j["mean_abs_offset_s"][key] = t.clips ? Num(t.mean_abs_offset_s[h]) : ordered_json(nullptr);
    j["max_abs_offset_s"][key] = t.clips ? Num(t.max_abs_offset_s[h]) : ordered_json(nullptr);
  }
  return j;
}

ordered_json BadInputJson(const BadInputCounts& bad) {
  ordered_json j;
  j["rows_total"] = bad.rows_total;
  j["rows_scored"] = bad.rows_scored;
  j["rows_excluded"] = bad.total_excluded();
  j["excluded_by_reason"] = bad.excluded;
  j["candidates_dropped"] = bad.candidates_dropped;
  j["rows_scored_with_fewer_than_k"] = bad.rows_partial_k;
  j["examples"] = bad.examples;
  return j;
}

Result<ordered_json> InputsJson(const ReportModel& model, const EvalOptions& o) {
  const ReportInputs& in = model.inputs;
  NAVI_ASSIGN_OR_RETURN(std::string clips_hash, HashFile(o.clips_path));
  ordered_json inputs;
  inputs["clips"] = {{"path", o.clips_path}, {"hash", clips_hash}, {"rows", in.clips.num_rows},
                     {"gt_non_finite", model.gt_non_finite}};
  for (const PredictionSet& s : in.sets) {
    NAVI_ASSIGN_OR_RETURN(std::string h, HashFile(s.path));
    inputs["predictions"][s.name] = {{"path", s.path}, {"hash", h}, {"k", s.k}, {"bad_input", BadInputJson(s.bad)}};
    if (s.num_waypoints != kNumFuture) inputs["predictions"][s.name]["waypoints"] = s.num_waypoints;
  }
  if (!o.commands_path.empty()) inputs["commands"] = {{"path", o.commands_path}, {"tokens", in.commands.size()}};
  if (!o.reasons_path.empty()) inputs["reasons"] = {{"path", o.reasons_path}, {"tokens", in.reasons.size()}};
  return inputs;
}

// Each comfort term's extreme over the entry's clips (the lowest and highest longitudinal
// acceleration, the largest absolute value of the others); null without clips.
ordered_json ComfortWorstJson(const std::vector<ComfortTerms>& terms) {
  const auto worst = WorstComfort(terms);
  ordered_json j;
  for (int k = 0; k < kNumComfortTerms; ++k) j[kComfortTermKeys[k]] = Num(worst[k]);
  return j;
}

ordered_json EntryJson(const Entry& e, const ReportModel& model) {
  const ClipTable& clips = model.inputs.clips;
  ordered_json j;
  j["kind"] = e.is_baseline ? "baseline" : "model";
  j["selection"] = e.selection_label;
  j["source"] = e.source;
  if (!e.excluded.empty()) j["excluded_by_reason"] = e.excluded;
  j["overall"] = SummaryJson(e.summary, &e.ci);
  j["nominal_time_truth"] =
      clips.has_keyframe_times ? SummaryJson(e.nominal_summary, &e.nominal_ci) : ordered_json(nullptr);
  j["collision"] = clips.has_agents ? CollisionJson(e.collision_summary) : ordered_json(nullptr);
  j["comfort_worst"] = ComfortWorstJson(e.comfort);
  if (!model.inputs.commands.empty()) j["per_command"] = BreakdownJson(e.per_command);
  j["per_scene"] = BreakdownJson(e.per_scene);
  return j;
}

// Each model entry's verdict with the two numbers it compared.
ordered_json SanityJson(const ReportModel& model) {
  const SanityCheck& check = model.sanity;
  ordered_json j;
  j["check"] = "each model entry's at-time Avg. L2 (mean of 1/2/3 s, m) against the constant-velocity baseline's; "
               "worse_than_cv: strictly greater";
  j["reference"] = check.cv_entry ? ordered_json(model.entries[*check.cv_entry].name) : ordered_json(nullptr);
  ordered_json entries = ordered_json::object();
  for (const SanityRow& row : check.rows) {
    const Entry& e = model.entries[row.entry];
    ordered_json r;
    r["selection"] = e.selection_label;
    r["verdict"] = std::string(SanityVerdictName(row.verdict));
    if (row.verdict == SanityVerdict::kNotChecked) r["reason"] = row.why_not_checked;
    // Over the clips both scored when the check was made; else each one's own mean.
    const ordered_json cv_own =
        check.cv_entry ? MeanOrNull(model.entries[*check.cv_entry].summary, kAtTimeAvg) : ordered_json(nullptr);
    r["at_time_avg_m"] = row.common_n ? Num(row.model_avg_m) : MeanOrNull(e.summary, kAtTimeAvg);
    r["cv_at_time_avg_m"] = row.common_n ? Num(row.cv_avg_m) : cv_own;
    // Only where the entry and cv scored different clips: the clips the two figures are over.
    const int64_t cv_n = check.cv_entry ? model.entries[*check.cv_entry].summary.n : 0;
    if (row.common_n && (row.common_n != e.summary.n || row.common_n != cv_n)) r["common_clips"] = row.common_n;
    entries[e.name] = r;
  }
  j["entries"] = entries;
  return j;
}

Status WriteJson(const EvalOptions& o, const char* file, const ordered_json& j) {
  return WriteFileAtomic((fs::path(o.out_dir) / file).string(), j.dump(2) + "\n");
}

// The at-time L2 of keyframe-protocol clips by UniAD's rule (every sample, a missing step adds 0).
ordered_json UniadAtTimeJson(const Entry& e) {
  ordered_json u;
  for (int h = 0; h < 3; ++h) {
    u[std::string(kHorizonKey[h])] =
        e.uniad_n ? Num(e.uniad_at_time_sum[h] / static_cast<double>(e.uniad_n)) : ordered_json(nullptr);
  }
  u["n"] = e.uniad_n;
  return u;
}

// One entry of metrics.json: the DESIGN.md keys in their order, then what the clips allow.
ordered_json MetricsEntryJson(const Entry& e, const ReportModel& model) {
  ordered_json j;
  j["selection"] = e.selection_label;
  for (int m = 0; m < kNumMetrics; ++m) {
    const MetricInfo& info = GetMetricInfo(m);
    if (info.json_name.empty()) continue;
    ordered_json& parent = info.json_group.empty() ? j : j[std::string(info.json_group)];
    parent[std::string(info.json_name)] = MeanOrNull(e.summary, m);
  }
  j["n"] = e.summary.n;
  // The collision rate as UniAD (at_time) and ST-P3 / VAD (averaged) report it, when the clips
  // carry agents.
  if (model.inputs.clips.has_agents) {
    const ordered_json c = CollisionJson(e.collision_summary);
    j["collision"] = {{"at_time", c["at_time"]}, {"averaged", c["averaged"]}, {"clips", c["clips"]}};
  }
  if (model.inputs.clips.keyframe_protocol) j["at_time_uniad"] = UniadAtTimeJson(e);
  // Only for a 3 s planner or 3 s clips, whose figures beyond 3 s are null for that reason.
  const int waypoints =
      e.pred_set >= 0 ? model.inputs.sets[e.pred_set].num_waypoints : model.inputs.clips.horizon_waypoints;
  if (waypoints != kNumFuture) j["horizon_s"] = waypoints * kStepS;
  return j;
}

}  // namespace

Status WriteMetricsJson(const ReportModel& model, const EvalOptions& o) {
  ordered_json metrics = ordered_json::object();
  for (const Entry& e : model.entries) metrics[e.name] = MetricsEntryJson(e, model);
  return WriteJson(o, "metrics.json", metrics);
}

Status WriteReportJson(const ReportModel& model, const EvalOptions& o) {
  ordered_json report;
  report["tool"] = {{"name", "eval-l2"}, {"version", std::string(kVersion)}};
  report["protocol"] = kProtocol;
  report["collision_protocol"] = model.inputs.clips.has_agents
                                     ? ordered_json(kCollisionProtocol)
                                     : ordered_json("not computed: the clips shard has no agents column");
  report["keyframe_timing"] = KeyframeTimingJson(model.keyframe_timing);
  report["comfort_protocol"] = kComfortProtocol;
  report["truth_comfort"] = {{"clips", model.truth_comfort.clips},
                             {"comfortable", model.truth_comfort.comfortable},
                             {"rate", Num(model.truth_comfort.rate())}};
  report["failure_threshold_m"] = o.failure_threshold_m;
  report["bootstrap"] = {{"resamples", o.bootstrap_resamples}, {"seed", o.seed}, {"interval", "percentile, 95 %"}};
  NAVI_ASSIGN_OR_RETURN(report["inputs"], InputsJson(model, o));
  report["sanity"] = SanityJson(model);
  ordered_json models = ordered_json::object();
  for (const Entry& e : model.entries) models[e.name] = EntryJson(e, model);
  report["models"] = models;
  report["paired_comparisons"] = PairsJson(model, model.pairs);
  report["single_trajectory_paired_comparisons"] = PairsJson(model, model.single_pairs);
  return WriteJson(o, "report.json", report);
}

}  // namespace navidrive::eval
