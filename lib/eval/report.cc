#include "eval/report.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <numeric>
#include <unordered_map>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "eval/baselines.h"
#include "eval/bootstrap.h"
#include "eval/collision.h"
#include "eval/inputs.h"
#include "shard/declared.h"
#include "shard/writer.h"
#include "util/file.h"
#include "util/hash.h"
#include "util/logging.h"
#include "util/version.h"
#include "viz/gltf.h"
#include "viz/plot.h"

namespace navidrive::eval {

namespace fs = std::filesystem;
using nlohmann::ordered_json;

bool EvalOptions::Check(std::string* why) const {
  if (clips_path.empty()) return *why = "--clips is required", false;
  if (out_dir.empty()) return *why = "--out (report directory) is required", false;
  if (!names.empty() && names.size() != predictions_paths.size()) {
    return *why = fmt::format("--name given {} times for {} --predictions", names.size(), predictions_paths.size()),
           false;
  }
  if (min_by != "ade" && min_by != "fde") return *why = "--min-by must be ade or fde", false;
  if (k < 0) return *why = "--k must be >= 0", false;
  if (!(failure_threshold_m > 0)) return *why = "--failure-threshold-m must be > 0", false;
  if (bootstrap_resamples < 0) return *why = "--bootstrap must be >= 0", false;
  if (num_samples < 0) return *why = "--samples must be >= 0", false;
  for (const std::string& b : baselines) {
    if (b != "none" && !ParseBaseline(b).ok()) return *why = fmt::format("unknown baseline '{}'", b), false;
  }
  if (predictions_paths.empty() && (baselines.empty() || (baselines.size() == 1 && baselines[0] == "none"))) {
    return *why = "nothing to score: give --predictions or a --baseline", false;
  }
  return true;
}

namespace {

constexpr const char* kProtocol =
    "Open-loop L2 in the current ego frame (x forward, y left), waypoints at t = 0.5 (i + 1) s. "
    "at_time (UniAD, the NaviDriveVLM code): error at the waypoint of t (indices 1, 3, 5, 11). "
    "averaged (ST-P3, VAD, AD-MLP): mean error over the waypoints up to t. "
    "min_ade_of_K / min_fde_of_K: per clip, the candidate with the lowest ADE / FDE against the ground truth "
    "(an oracle choice); single: the first candidate (or a baseline's one trajectory). "
    "failure_rate: fraction of clips with L2 at 6 s above the threshold.";

constexpr const char* kNominalTimeProtocol =
    "Diagnostic, beside the headline figures: the same selection rule and errors, with the ground truth re-timed "
    "from its keyframes' times (keyframe_time_s) to the nominal 0.5 (i + 1) s - linear between the keyframes "
    "around each time, the last segment's velocity past the last one. nuScenes keyframes come every 0.45-0.55 s, "
    "so the keyframe truth 'at 1 s' is where the car was at the second future keyframe; the difference between "
    "the two is the part of the error that is keyframe timing, which the past keyframes' times do not foretell.";

constexpr const char* kCollisionProtocol =
    "Ego box 1.85 m x 4.084 m centred on each future waypoint, oriented along the segment from the previous "
    "waypoint (origin before the first; a segment under 5 cm keeps the previous heading); agent boxes of the "
    "same future keyframe from the clips' agents column; oriented-box overlap by the separating axis theorem. "
    "Steps where the ground-truth trajectory itself collides are masked out (numerator and denominator). "
    "at_time: rate at the step of t; averaged: mean of the per-step rates up to t.";

// One scored model entry.
struct Entry {
  std::string name;
  std::string kind;       // "model" | "baseline"
  std::string selection;  // "min_ade_of_6", "single", ...
  std::string source;     // file or baseline description
  int pred_set = -1;      // index into the prediction sets (models)
  std::vector<int64_t> clip_rows;
  std::vector<int64_t> pred_rows;  // models: row in the prediction set
  std::vector<ClipScore> scores;
  std::vector<MetricRow> metrics;
  std::vector<uint16_t> collision;  // per scored clip (when agents exist)
  std::vector<double> baseline_xy;  // baselines: n x 24
  CollisionSummary collision_summary;
  std::map<std::string, int64_t> excluded;  // baselines: reason -> clips
  Summary summary;
  std::vector<Interval> ci;
  std::vector<MetricRow> nominal_metrics;  // against the truth at the nominal times, where the clips have them
  Summary nominal_summary;
  std::vector<Interval> nominal_ci;
  std::unordered_map<int64_t, int64_t> index_of_clip;
  const double* Trajectory(int64_t i, const std::vector<PredictionSet>& sets) const {
    if (pred_set < 0) return baseline_xy.data() + i * kValuesPerCandidate;
    return sets[pred_set].candidates(pred_rows[i]) + static_cast<int64_t>(scores[i].selected) * kValuesPerCandidate;
  }
};

ordered_json Num(double v, int decimals = 6) {
  if (!std::isfinite(v)) return nullptr;
  const double s = std::pow(10.0, decimals);
  return std::round(v * s) / s;
}

std::string Fmt(double v, int decimals = 3) { return std::isfinite(v) ? fmt::format("{:.{}f}", v, decimals) : "—"; }

std::string Stem(const std::string& path) { return fs::path(path).stem().string(); }

std::string ShortToken(const std::string& t) { return t.substr(0, std::min<size_t>(8, t.size())); }

std::string HtmlEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

void ScoreEntryRow(Entry& e, int64_t clip_row, int64_t pred_row, const ClipScore& s, const double* traj,
                   const ClipTable& clips, const std::vector<uint16_t>& gt_collision, double threshold) {
  e.index_of_clip[clip_row] = static_cast<int64_t>(e.clip_rows.size());
  e.clip_rows.push_back(clip_row);
  if (pred_row >= 0) e.pred_rows.push_back(pred_row);
  e.scores.push_back(s);
  e.metrics.push_back(PerClipMetrics(s, threshold));
  if (clips.has_agents) {
    const int64_t a0 = clips.agent_offsets[clip_row], a1 = clips.agent_offsets[clip_row + 1];
    const uint16_t mask = CollisionMask(traj, clips.agents.data() + a0, a1 - a0);
    e.collision.push_back(mask);
    AddCollision(mask, gt_collision[clip_row], &e.collision_summary);
  }
}

ordered_json SummaryJson(const Summary& s, const std::vector<Interval>* ci) {
  ordered_json j;
  j["n"] = s.n;
  for (int m = 0; m < kNumMetrics; ++m) {
    const MetricInfo& info = GetMetricInfo(m);
    ordered_json v;
    v["value"] = s.n ? Num(s.mean[m]) : ordered_json(nullptr);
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
    const std::string key = fmt::format("col_{}s", h + 1);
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

}  // namespace

Status RunEval(const EvalOptions& o, EvalResult* result) {
  std::string why;
  if (!o.Check(&why)) return Status::InvalidArgument("{}", why);
  std::error_code ec;
  fs::create_directories(o.out_dir, ec);
  if (ec) return Status::IOError("cannot create report directory {}: {}", o.out_dir, ec.message());

  ASSIGN_OR_RETURN(ClipTable clips, LoadClips(o.clips_path));
  log::Info("clips: {} rows from {}{}{}", clips.num_rows, o.clips_path, clips.has_agents ? ", with agents" : "",
            clips.has_cameras ? ", with cameras" : "");
  int64_t gt_bad = 0;
  for (uint8_t ok : clips.gt_ok) gt_bad += !ok;
  if (gt_bad) log::Warn("{} clips have non-finite ground truth: excluded from every entry", gt_bad);

  std::unordered_map<std::string, std::string> commands, reasons;
  if (!o.commands_path.empty()) {
    ASSIGN_OR_RETURN(commands, LoadTokenStrings(o.commands_path, "commands", "command"));
  }
  if (!o.reasons_path.empty()) {
    ASSIGN_OR_RETURN(reasons, LoadTokenStrings(o.reasons_path, "reasons", "text"));
  }

  std::vector<uint16_t> gt_collision(clips.num_rows, 0);
  if (clips.has_agents) {
    for (int64_t r = 0; r < clips.num_rows; ++r) {
      if (!clips.gt_ok[r]) continue;
      const int64_t a0 = clips.agent_offsets[r], a1 = clips.agent_offsets[r + 1];
      gt_collision[r] = CollisionMask(clips.gt(r), clips.agents.data() + a0, a1 - a0);
    }
  }

  // ---- prediction shards ----
  std::vector<PredictionSet> sets;
  std::vector<Entry> entries;
  ASSIGN_OR_RETURN(const Selection min_rule, ParseMinRule(o.min_by));
  LoadPredictionOptions lo;
  lo.k = o.k;
  lo.drop_invalid_candidates = o.drop_invalid_candidates;
  for (size_t p = 0; p < o.predictions_paths.size(); ++p) {
    const std::string name = o.names.empty() ? Stem(o.predictions_paths[p]) : o.names[p];
    ASSIGN_OR_RETURN(PredictionSet set, LoadPredictions(o.predictions_paths[p], name, clips, lo));
    log::Info("{}: {} rows, {} scored, {} excluded, K = {}", o.predictions_paths[p], set.bad.rows_total,
              set.bad.rows_scored, set.bad.total_excluded(), set.k);
    for (const auto& [reason, n] : set.bad.excluded) log::Warn("{}: excluded {} rows: {}", name, n, reason);
    sets.push_back(std::move(set));
  }
  for (size_t p = 0; p < sets.size(); ++p) {
    const PredictionSet& set = sets[p];
    std::vector<Selection> rules = {min_rule};
    if (set.k > 1) rules.push_back(Selection::kSingle);
    for (Selection rule : rules) {
      Entry e;
      e.kind = "model";
      e.pred_set = static_cast<int>(p);
      e.selection = SelectionLabel(rule, set.k);
      e.name = rule == Selection::kSingle && set.k > 1 ? set.name + ".single" : set.name;
      e.source = set.path;
      for (int64_t i = 0; i < static_cast<int64_t>(set.clip_row.size()); ++i) {
        const ClipScore s = ScoreClip(clips.gt(set.clip_row[i]), set.candidates(i), set.num_candidates[i], rule);
        const double* traj = set.candidates(i) + static_cast<int64_t>(s.selected) * kValuesPerCandidate;
        ScoreEntryRow(e, set.clip_row[i], i, s, traj, clips, gt_collision, o.failure_threshold_m);
        if (clips.has_keyframe_times && clips.nominal_ok[set.clip_row[i]]) {
          const ClipScore sn =
              ScoreClip(clips.nominal_gt(set.clip_row[i]), set.candidates(i), set.num_candidates[i], rule);
          e.nominal_metrics.push_back(PerClipMetrics(sn, o.failure_threshold_m));
        }
      }
      entries.push_back(std::move(e));
    }
  }
  // ---- baselines ----
  for (const std::string& bname : o.baselines) {
    if (bname == "none") continue;
    ASSIGN_OR_RETURN(const Baseline b, ParseBaseline(bname));
    Entry e;
    e.kind = "baseline";
    e.name = std::string(BaselineName(b));
    e.selection = "single";
    e.source = std::string(BaselineDescription(b));
    double traj[kValuesPerCandidate];
    for (int64_t r = 0; r < clips.num_rows; ++r) {
      if (!clips.gt_ok[r]) {
        ++e.excluded["gt_non_finite"];
        continue;
      }
      if (!clips.ego_ok[r]) {
        ++e.excluded["ego_state_non_finite"];
        continue;
      }
      if (b == Baseline::kConstantVelocity) {
        ConstantVelocity(clips.speed_mps[r], traj);
      } else {
        ConstantAccelYawRate(clips.speed_mps[r], clips.accel_x_mps2[r], clips.yaw_rate_rps[r], traj);
      }
      e.baseline_xy.insert(e.baseline_xy.end(), traj, traj + kValuesPerCandidate);
      const ClipScore s = ScoreClip(clips.gt(r), traj, 1, Selection::kSingle);
      ScoreEntryRow(e, r, -1, s, traj, clips, gt_collision, o.failure_threshold_m);
      if (clips.has_keyframe_times && clips.nominal_ok[r]) {
        e.nominal_metrics.push_back(PerClipMetrics(ScoreClip(clips.nominal_gt(r), traj, 1, Selection::kSingle),
                                                   o.failure_threshold_m));
      }
    }
    for (const auto& [reason, n] : e.excluded) log::Warn("baseline {}: excluded {} clips: {}", e.name, n, reason);
    entries.push_back(std::move(e));
  }

  // ---- summaries and intervals ----
  for (size_t i = 0; i < entries.size(); ++i) {
    Entry& e = entries[i];
    e.summary = Summarize(e.metrics);
    e.ci = BootstrapMeanCI(e.metrics.empty() ? nullptr : e.metrics[0].data(), static_cast<int64_t>(e.metrics.size()),
                           kNumMetrics, o.bootstrap_resamples, o.seed + i);
    if (e.summary.n == 0) log::Warn("{}: no clip scored; its numbers are null", e.name);
    e.nominal_summary = Summarize(e.nominal_metrics);
    e.nominal_ci = BootstrapMeanCI(e.nominal_metrics.empty() ? nullptr : e.nominal_metrics[0].data(),
                                   static_cast<int64_t>(e.nominal_metrics.size()), kNumMetrics, o.bootstrap_resamples,
                                   o.seed + 5000 + i);
  }
  // How far the keyframes are from their nominal times, at 1, 2 and 3 s.
  ordered_json keyframe_timing;
  if (clips.has_keyframe_times) {
    int64_t usable = 0;
    double abs_sum[3] = {0, 0, 0}, abs_max[3] = {0, 0, 0};
    for (int64_t r = 0; r < clips.num_rows; ++r) {
      if (!clips.nominal_ok[r]) continue;
      ++usable;
      for (int h = 0; h < 3; ++h) {
        const int i = kHorizonIndex[h];
        const double d = std::abs(clips.future_time_s[r * kNumFuture + i] - kStepS * (i + 1));
        abs_sum[h] += d;
        abs_max[h] = std::max(abs_max[h], d);
      }
    }
    keyframe_timing["protocol"] = kNominalTimeProtocol;
    keyframe_timing["clips"] = usable;
    keyframe_timing["clips_unusable"] = clips.num_rows - usable;
    for (int h = 0; h < 3; ++h) {
      const std::string key = fmt::format("{}s", h + 1);
      keyframe_timing["mean_abs_offset_s"][key] = usable ? Num(abs_sum[h] / usable) : ordered_json(nullptr);
      keyframe_timing["max_abs_offset_s"][key] = usable ? Num(abs_max[h]) : ordered_json(nullptr);
    }
    if (usable < clips.num_rows) {
      log::Warn("{} clips have keyframe times that are not finite and increasing (or no finite truth): left out of "
                "the nominal-time diagnostic", clips.num_rows - usable);
    }
  } else {
    keyframe_timing = "not computed: the clips shard has no keyframe_time_s column";
  }

  // ---- metrics.json (the DESIGN.md keys) ----
  ordered_json metrics_json = ordered_json::object();
  for (const Entry& e : entries) {
    const Summary& s = e.summary;
    auto v = [&](int m) { return s.n ? Num(s.mean[m]) : ordered_json(nullptr); };
    ordered_json j;
    j["selection"] = e.selection;
    j["at_time"] = {{"l2_1s", v(kAtTime1s)}, {"l2_2s", v(kAtTime2s)}, {"l2_3s", v(kAtTime3s)}, {"l2_6s", v(kAtTime6s)}};
    j["averaged"] = {{"l2_1s", v(kAveraged1s)}, {"l2_2s", v(kAveraged2s)}, {"l2_3s", v(kAveraged3s)}};
    j["ade"] = v(kAde);
    j["fde"] = v(kFde);
    j["failure_rate"] = v(kFailure);
    j["n"] = s.n;
    metrics_json[e.name] = j;
  }
  RETURN_IF_ERROR(WriteFileAtomic((fs::path(o.out_dir) / "metrics.json").string(), metrics_json.dump(2) + "\n"));

  // ---- breakdowns ----
  auto breakdown = [&](const Entry& e, auto key_of) {
    std::map<std::string, std::vector<int64_t>> groups;
    for (int64_t i = 0; i < static_cast<int64_t>(e.clip_rows.size()); ++i) groups[key_of(e.clip_rows[i])].push_back(i);
    return groups;
  };
  auto command_of = [&](int64_t row) {
    auto it = commands.find(clips.tokens[row]);
    return it == commands.end() ? std::string("(no command)") : it->second;
  };
  auto scene_of = [&](int64_t row) { return clips.scene_names[row]; };
  auto group_json = [&](const Entry& e, const std::map<std::string, std::vector<int64_t>>& groups, uint64_t seed) {
    ordered_json j = ordered_json::object();
    for (const auto& [key, idx] : groups) {
      const Summary s = Summarize(e.metrics, &idx);
      std::vector<double> sub(idx.size() * kNumMetrics);
      for (size_t i = 0; i < idx.size(); ++i) std::copy(e.metrics[idx[i]].begin(), e.metrics[idx[i]].end(), sub.begin() + i * kNumMetrics);
      const auto ci = BootstrapMeanCI(sub.data(), static_cast<int64_t>(idx.size()), kNumMetrics, o.bootstrap_resamples,
                                      seed);
      j[key] = SummaryJson(s, &ci);
    }
    return j;
  };

  // ---- paired comparisons: every pair of headline entries (models' min-of-K and baselines) ----
  std::vector<size_t> headline;
  for (size_t i = 0; i < entries.size(); ++i) {
    if (entries[i].kind == "baseline" || entries[i].name.find(".single") == std::string::npos) headline.push_back(i);
  }
  ordered_json paired = ordered_json::array();
  struct PairRow {
    std::string a, b;
    PairedComparison at_avg, ade;
  };
  std::vector<PairRow> pair_rows;
  for (size_t x = 0; x < headline.size(); ++x) {
    for (size_t y = x + 1; y < headline.size(); ++y) {
      const Entry& A = entries[headline[x]];
      const Entry& B = entries[headline[y]];
      std::vector<double> a_avg, b_avg, a_ade, b_ade;
      for (size_t i = 0; i < A.clip_rows.size(); ++i) {
        auto it = B.index_of_clip.find(A.clip_rows[i]);
        if (it == B.index_of_clip.end()) continue;
        a_avg.push_back(A.metrics[i][kAtTimeAvg]);
        b_avg.push_back(B.metrics[it->second][kAtTimeAvg]);
        a_ade.push_back(A.metrics[i][kAde]);
        b_ade.push_back(B.metrics[it->second][kAde]);
      }
      PairRow pr{A.name, B.name, PairedBootstrap(a_avg, b_avg, o.bootstrap_resamples, o.seed + 1000 + x * 97 + y),
                 PairedBootstrap(a_ade, b_ade, o.bootstrap_resamples, o.seed + 2000 + x * 97 + y)};
      auto pj = [](const PairedComparison& c, const char* label) {
        ordered_json j;
        j["label"] = label;
        j["n_common_clips"] = c.n;
        j["mean_a"] = c.n ? Num(c.mean_a) : ordered_json(nullptr);
        j["mean_b"] = c.n ? Num(c.mean_b) : ordered_json(nullptr);
        j["mean_diff_a_minus_b"] = c.n ? Num(c.mean_diff) : ordered_json(nullptr);
        j["ci95"] = c.n ? ordered_json{Num(c.ci.lo), Num(c.ci.hi)} : ordered_json(nullptr);
        j["p_value_two_sided"] = c.n ? Num(c.p_value) : ordered_json(nullptr);
        return j;
      };
      ordered_json j;
      j["a"] = {{"name", A.name}, {"selection", A.selection}};
      j["b"] = {{"name", B.name}, {"selection", B.selection}};
      j["at_time.avg"] = pj(pr.at_avg, "mean of at-time L2 at 1/2/3 s (m), paired bootstrap on common tokens");
      j["ade"] = pj(pr.ade, "ADE (m), paired bootstrap on common tokens");
      paired.push_back(j);
      pair_rows.push_back(std::move(pr));
    }
  }

  // ---- report.json ----
  ordered_json report;
  report["tool"] = {{"name", "eval-l2"}, {"version", std::string(kVersion)}};
  report["protocol"] = kProtocol;
  report["collision_protocol"] = clips.has_agents ? ordered_json(kCollisionProtocol)
                                                  : ordered_json("not computed: the clips shard has no agents column");
  report["keyframe_timing"] = keyframe_timing;
  report["failure_threshold_m"] = o.failure_threshold_m;
  report["bootstrap"] = {{"resamples", o.bootstrap_resamples}, {"seed", o.seed}, {"interval", "percentile, 95 %"}};
  {
    ASSIGN_OR_RETURN(std::string clips_hash, HashFile(o.clips_path));
    ordered_json inputs;
    inputs["clips"] = {{"path", o.clips_path}, {"hash", clips_hash}, {"rows", clips.num_rows},
                       {"gt_non_finite", gt_bad}};
    for (const PredictionSet& s : sets) {
      ASSIGN_OR_RETURN(std::string h, HashFile(s.path));
      ordered_json bad;
      bad["rows_total"] = s.bad.rows_total;
      bad["rows_scored"] = s.bad.rows_scored;
      bad["rows_excluded"] = s.bad.total_excluded();
      bad["excluded_by_reason"] = s.bad.excluded;
      bad["candidates_dropped"] = s.bad.candidates_dropped;
      bad["rows_scored_with_fewer_than_k"] = s.bad.rows_partial_k;
      bad["examples"] = s.bad.examples;
      inputs["predictions"][s.name] = {{"path", s.path}, {"hash", h}, {"k", s.k}, {"bad_input", bad}};
    }
    if (!o.commands_path.empty()) inputs["commands"] = {{"path", o.commands_path}, {"tokens", commands.size()}};
    if (!o.reasons_path.empty()) inputs["reasons"] = {{"path", o.reasons_path}, {"tokens", reasons.size()}};
    report["inputs"] = inputs;
  }
  ordered_json models = ordered_json::object();
  for (size_t i = 0; i < entries.size(); ++i) {
    const Entry& e = entries[i];
    ordered_json j;
    j["kind"] = e.kind;
    j["selection"] = e.selection;
    j["source"] = e.source;
    if (!e.excluded.empty()) j["excluded_by_reason"] = e.excluded;
    j["overall"] = SummaryJson(e.summary, &e.ci);
    j["nominal_time_truth"] = clips.has_keyframe_times ? SummaryJson(e.nominal_summary, &e.nominal_ci)
                                                       : ordered_json(nullptr);
    j["collision"] = clips.has_agents ? CollisionJson(e.collision_summary) : ordered_json(nullptr);
    if (!commands.empty()) j["per_command"] = group_json(e, breakdown(e, command_of), o.seed + 3000 + i);
    j["per_scene"] = group_json(e, breakdown(e, scene_of), o.seed + 4000 + i);
    models[e.name] = j;
  }
  report["models"] = models;
  report["paired_comparisons"] = paired;
  RETURN_IF_ERROR(WriteFileAtomic((fs::path(o.out_dir) / "report.json").string(), report.dump(2) + "\n"));

  // ---- per_clip.arrow (declared metrics schema + selected candidate and collision bits) ----
  {
    ASSIGN_OR_RETURN(const shard::DeclaredSchema* declared, shard::FindDeclaredSchema("metrics"));
    shard::Schema schema = declared->ToSchema();
    schema.fields.push_back({"selected_candidate", shard::DataType::Int32(), false,
                             {{"description", "index of the scored candidate (0 for single)"}}});
    schema.fields.push_back({"collision_mask", shard::DataType::Int32(), true,
                             {{"description", "bit i: the scored trajectory's ego box overlaps an agent at waypoint i; "
                                              "null without agents"}}});
    schema.fields.push_back({"gt_collision_mask", shard::DataType::Int32(), true,
                             {{"description", "bit i: the ground truth's ego box overlaps an agent at waypoint i (these "
                                              "steps are masked in the collision rate); null without agents"}}});
    shard::ShardMetadata meta = declared->BaseMetadata("eval-l2");
    meta.params_json = fmt::format(R"({{"min_by": "{}", "k": {}, "failure_threshold_m": {}}})", o.min_by, o.k,
                                   o.failure_threshold_m);
    meta.StampOnto(&schema);
    ASSIGN_OR_RETURN(auto writer, shard::ShardWriter::Open((fs::path(o.out_dir) / "per_clip.arrow").string(), schema));
    for (const Entry& e : entries) {
      for (size_t i = 0; i < e.clip_rows.size(); ++i) {
        RETURN_IF_ERROR(writer->column<shard::StringBuilder>("token").Append(clips.tokens[e.clip_rows[i]]));
        RETURN_IF_ERROR(writer->column<shard::StringBuilder>("model").Append(e.name));
        RETURN_IF_ERROR(writer->column<shard::StringBuilder>("selection").Append(e.selection));
        writer->column<shard::FixedSizeListBuilder>("l2_m").AppendValues(e.scores[i].l2_m.data());
        writer->column<shard::NumericBuilder<double>>("ade_m").Append(e.scores[i].ade_m);
        writer->column<shard::NumericBuilder<double>>("fde_m").Append(e.scores[i].fde_m);
        writer->column<shard::NumericBuilder<int32_t>>("selected_candidate").Append(e.scores[i].selected);
        auto& cm = writer->column<shard::NumericBuilder<int32_t>>("collision_mask");
        auto& gm = writer->column<shard::NumericBuilder<int32_t>>("gt_collision_mask");
        if (clips.has_agents) {
          cm.Append(e.collision[i]);
          gm.Append(gt_collision[e.clip_rows[i]]);
        } else {
          cm.AppendNull();
          gm.AppendNull();
        }
        RETURN_IF_ERROR(writer->EndRows(1));
      }
    }
    RETURN_IF_ERROR(writer->Finish());
  }

  // ---- report.md (the paper's layout) ----
  std::string md;
  md += "# eval-l2 report\n\n";
  md += fmt::format("Clips: `{}` ({} rows). Failure threshold {} m. 95 % CIs: percentile bootstrap over clips, "
                    "{} resamples, seed {}.\n\n",
                    o.clips_path, clips.num_rows, o.failure_threshold_m, o.bootstrap_resamples, o.seed);
  md += "Protocol: " + std::string(kProtocol) + "\n\n";
  auto l2_table = [&](const char* title, int m1, int m2, int m3, int mavg, bool nominal = false) {
    std::string t = fmt::format("## {}\n\n| Method | Selection | L2 (m) 1s | 2s | 3s | Avg. | Avg. 95 % CI | n |\n"
                                "|---|---|---|---|---|---|---|---|\n",
                                title);
    for (const Entry& e : entries) {
      const Summary& s = nominal ? e.nominal_summary : e.summary;
      const std::vector<Interval>& ci = nominal ? e.nominal_ci : e.ci;
      auto v = [&](int m) { return s.n ? Fmt(s.mean[m]) : std::string("—"); };
      t += fmt::format("| {} | {} | {} | {} | {} | {} | {} | {} |\n", e.name, e.selection, v(m1), v(m2), v(m3), v(mavg),
                       s.n ? fmt::format("[{}, {}]", Fmt(ci[mavg].lo), Fmt(ci[mavg].hi)) : "—", s.n);
    }
    return t + "\n";
  };
  md += l2_table("L2 at time t (UniAD / NaviDriveVLM convention)", kAtTime1s, kAtTime2s, kAtTime3s, kAtTimeAvg);
  md += l2_table("L2 averaged up to t (ST-P3 / VAD convention)", kAveraged1s, kAveraged2s, kAveraged3s, kAveragedAvg);
  if (clips.has_keyframe_times) {
    md += l2_table("L2 at time t against the truth at the nominal times (diagnostic)", kAtTime1s, kAtTime2s, kAtTime3s,
                   kAtTimeAvg, true);
    md += std::string(kNominalTimeProtocol) + " Mean |keyframe time - nominal time|: ";
    for (int h = 0; h < 3; ++h) {
      const auto& v = keyframe_timing["mean_abs_offset_s"][fmt::format("{}s", h + 1)];
      md += fmt::format("{}{} s at {} s", h ? ", " : "", v.is_null() ? std::string("—") : Fmt(v.get<double>()), h + 1);
    }
    md += ".\n\n";
  }
  md += "## Long horizon\n\n| Method | Selection | L2 at 6 s (m) | ADE (m) | FDE (m) | Failure rate (6 s > " +
        Fmt(o.failure_threshold_m, 1) + " m) | n |\n|---|---|---|---|---|---|---|\n";
  for (const Entry& e : entries) {
    const Summary& s = e.summary;
    auto v = [&](int m) { return s.n ? Fmt(s.mean[m]) : std::string("—"); };
    md += fmt::format("| {} | {} | {} | {} | {} | {} | {} |\n", e.name, e.selection, v(kAtTime6s), v(kAde), v(kFde),
                      s.n ? Fmt(100 * s.mean[kFailure], 1) + " %" : "—", s.n);
  }
  md += "\n";
  if (clips.has_agents) {
    md += "## Collision rate (%)\n\nProtocol: " + std::string(kCollisionProtocol) +
          "\n\n| Method | Selection | at-time 1s | 2s | 3s | Avg. | averaged 1s | 2s | 3s | Avg. |\n"
          "|---|---|---|---|---|---|---|---|---|---|\n";
    for (const Entry& e : entries) {
      const CollisionSummary& c = e.collision_summary;
      double at[3], av[3];
      for (int h = 0; h < 3; ++h) {
        at[h] = 100 * c.AtTime(kHorizonIndex[h]);
        av[h] = 100 * c.Averaged(kHorizonIndex[h]);
      }
      md += fmt::format("| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n", e.name, e.selection, Fmt(at[0], 2),
                        Fmt(at[1], 2), Fmt(at[2], 2), Fmt((at[0] + at[1] + at[2]) / 3, 2), Fmt(av[0], 2), Fmt(av[1], 2),
                        Fmt(av[2], 2), Fmt((av[0] + av[1] + av[2]) / 3, 2));
    }
    md += "\n";
  } else {
    md += "Collision rate: not computed (the clips shard has no `agents` column).\n\n";
  }
  if (!sets.empty()) {
    md += "## Bad input (excluded explicitly, never averaged in)\n\n| Predictions | rows | scored | excluded | by "
          "reason |\n|---|---|---|---|---|\n";
    for (const PredictionSet& s : sets) {
      std::string reasons_s;
      for (const auto& [r, n] : s.bad.excluded) reasons_s += fmt::format("{}{}: {}", reasons_s.empty() ? "" : ", ", r, n);
      md += fmt::format("| {} | {} | {} | {} | {} |\n", s.name, s.bad.rows_total, s.bad.rows_scored,
                        s.bad.total_excluded(), reasons_s.empty() ? "none" : reasons_s);
    }
    md += "\n";
  }
  for (const Entry& e : entries) {
    if (e.excluded.empty()) continue;
    std::string reasons_s;
    for (const auto& [r, n] : e.excluded) reasons_s += fmt::format("{}{}: {}", reasons_s.empty() ? "" : ", ", r, n);
    md += fmt::format("Baseline `{}` excluded clips: {}.\n\n", e.name, reasons_s);
  }
  if (!commands.empty()) {
    md += "## Per command (at-time Avg. L2 of 1/2/3 s, m; n in parentheses)\n\n| Command |";
    for (size_t h : headline) md += " " + entries[h].name + " |";
    md += "\n|---|";
    for (size_t h = 0; h < headline.size(); ++h) md += "---|";
    md += "\n";
    std::map<std::string, int> all_commands;
    for (size_t h : headline) {
      for (const auto& [k, v] : breakdown(entries[h], command_of)) all_commands[k] += static_cast<int>(v.size());
    }
    for (const auto& [cmd, unused] : all_commands) {
      md += "| " + cmd + " |";
      for (size_t h : headline) {
        auto groups = breakdown(entries[h], command_of);
        auto it = groups.find(cmd);
        if (it == groups.end()) {
          md += " — |";
          continue;
        }
        const Summary s = Summarize(entries[h].metrics, &it->second);
        md += fmt::format(" {} ({}) |", Fmt(s.mean[kAtTimeAvg]), s.n);
      }
      md += "\n";
    }
    md += "\n";
  }
  if (!pair_rows.empty()) {
    md += "## Paired comparisons (common tokens; a − b; paired bootstrap, two-sided p)\n\n| a | b | n | Δ at-time "
          "Avg. L2 (m) | 95 % CI | p | Δ ADE (m) | 95 % CI | p |\n|---|---|---|---|---|---|---|---|---|\n";
    for (const PairRow& p : pair_rows) {
      md += fmt::format("| {} | {} | {} | {} | [{}, {}] | {} | {} | [{}, {}] | {} |\n", p.a, p.b, p.at_avg.n,
                        Fmt(p.at_avg.mean_diff), Fmt(p.at_avg.ci.lo), Fmt(p.at_avg.ci.hi), Fmt(p.at_avg.p_value, 4),
                        Fmt(p.ade.mean_diff), Fmt(p.ade.ci.lo), Fmt(p.ade.ci.hi), Fmt(p.ade.p_value, 4));
    }
    md += "\n";
  }
  md += "Per-scene breakdowns, CIs of every metric and the exclusion examples are in `report.json`; per-clip errors in "
        "`per_clip.arrow`.\n";
  RETURN_IF_ERROR(WriteFileAtomic((fs::path(o.out_dir) / "report.md").string(), md));

  // ---- figures ----
  std::vector<std::string> figure_html;
  if (o.figures && !entries.empty()) {
    std::vector<viz::Series> series;
    for (const Entry& e : entries) {
      if (e.summary.n == 0) continue;
      viz::Series s;
      s.name = e.name + " (" + e.selection + ")";
      std::array<double, kNumFuture> mean{};
      for (const ClipScore& c : e.scores) {
        for (int i = 0; i < kNumFuture; ++i) mean[i] += c.l2_m[i];
      }
      for (int i = 0; i < kNumFuture; ++i) {
        s.x.push_back(kStepS * (i + 1));
        s.y.push_back(mean[i] / static_cast<double>(e.scores.size()));
      }
      series.push_back(std::move(s));
    }
    RETURN_IF_ERROR(viz::WriteLinePlot((fs::path(o.out_dir) / "l2_vs_horizon.png").string(),
                                       "Mean L2 at each waypoint (at-time convention)", "t (s)", "L2 (m)", series));
    figure_html.push_back(
        "<figure><img src=\"l2_vs_horizon.png\" alt=\"L2 vs horizon\"><figcaption>Mean L2 error at each waypoint "
        "(at-time), per model entry and selection.</figcaption></figure>");
    if (!commands.empty()) {
      std::vector<std::string> cats;
      std::map<std::string, int> all;
      for (size_t h : headline) {
        for (const auto& [k, v] : breakdown(entries[h], command_of)) all[k] += 1;
      }
      for (const auto& [k, v] : all) cats.push_back(k);
      std::vector<std::string> names;
      std::vector<std::vector<double>> values;
      for (size_t h : headline) {
        names.push_back(entries[h].name + " (" + entries[h].selection + ")");
        auto groups = breakdown(entries[h], command_of);
        std::vector<double> row;
        for (const std::string& c : cats) {
          auto it = groups.find(c);
          row.push_back(it == groups.end() ? NAN : Summarize(entries[h].metrics, &it->second).mean[kAtTimeAvg]);
        }
        values.push_back(std::move(row));
      }
      RETURN_IF_ERROR(viz::WriteBarChart((fs::path(o.out_dir) / "per_command.png").string(),
                                         "At-time Avg. L2 (1/2/3 s) per command", "L2 (m)", cats, names, values));
      figure_html.push_back(
          "<figure><img src=\"per_command.png\" alt=\"per command\"><figcaption>Mean of at-time L2 at 1/2/3 s per "
          "high-level command.</figcaption></figure>");
    }

    // Samples: from the first model entry (or the first baseline), spread over its ADE ranks.
    const Entry& focus = entries.front();
    std::vector<int64_t> picks;  // indices into focus
    if (!o.sample_tokens.empty()) {
      for (const std::string& t : o.sample_tokens) {
        auto it = clips.row_of_token.find(t);
        if (it == clips.row_of_token.end()) return Status::InvalidArgument("--sample-token {} is not in the clips", t);
        auto jt = focus.index_of_clip.find(it->second);
        if (jt == focus.index_of_clip.end()) return Status::InvalidArgument("--sample-token {} was not scored", t);
        picks.push_back(jt->second);
      }
    } else if (!focus.scores.empty() && o.num_samples > 0) {
      std::vector<int64_t> order(focus.scores.size());
      std::iota(order.begin(), order.end(), 0);
      std::stable_sort(order.begin(), order.end(),
                       [&](int64_t a, int64_t b) { return focus.scores[a].ade_m < focus.scores[b].ade_m; });
      const int n = std::min<int>(o.num_samples, static_cast<int>(order.size()));
      for (int s = 0; s < n; ++s) {
        const int64_t rank = n == 1 ? 0 : static_cast<int64_t>(std::llround(s * (order.size() - 1.0) / (n - 1)));
        if (picks.empty() || picks.back() != order[rank]) picks.push_back(order[rank]);
      }
    }
    int64_t overlays = 0;
    for (size_t s = 0; s < picks.size(); ++s) {
      const int64_t i = picks[s];
      const int64_t row = focus.clip_rows[i];
      const std::string& token = clips.tokens[row];
      const std::string tag = fmt::format("{}_{}", s, ShortToken(token));
      viz::BevScene scene;
      scene.title = fmt::format("{} ({}), clip {}", focus.name, focus.selection, ShortToken(token));
      scene.notes.push_back(fmt::format("scene {}  ADE {} m  FDE {} m  L2@3s {} m", clips.scene_names[row],
                                        Fmt(focus.scores[i].ade_m), Fmt(focus.scores[i].fde_m),
                                        Fmt(focus.scores[i].l2_m[5])));
      if (auto it = commands.find(token); it != commands.end()) scene.notes.push_back("command: " + it->second);
      scene.gt_xy.assign(clips.gt(row), clips.gt(row) + kValuesPerCandidate);
      if (focus.pred_set >= 0) {
        const PredictionSet& set = sets[focus.pred_set];
        const int64_t pr = focus.pred_rows[i];
        for (int c = 0; c < set.num_candidates[pr]; ++c) {
          const double* p = set.candidates(pr) + static_cast<int64_t>(c) * kValuesPerCandidate;
          scene.candidates.emplace_back(p, p + kValuesPerCandidate);
        }
      } else {
        const double* p = focus.Trajectory(i, sets);
        scene.candidates.emplace_back(p, p + kValuesPerCandidate);
      }
      scene.selected = focus.scores[i].selected;
      if (clips.has_agents) {
        for (int64_t a = clips.agent_offsets[row]; a < clips.agent_offsets[row + 1]; ++a) {
          const AgentBox& ab = clips.agents[a];
          scene.agents.push_back({ab.box.cx, ab.box.cy, ab.box.length, ab.box.width, ab.box.yaw, ab.frame});
        }
      }
      const std::string bev = "bev_" + tag + ".png";
      RETURN_IF_ERROR(viz::WriteBevPlot((fs::path(o.out_dir) / bev).string(), scene));
      std::string fig = fmt::format(
          "<figure><img src=\"{}\" alt=\"BEV {}\"><figcaption>Bird's-eye view of clip <code>{}</code>: ground truth "
          "(green), the {} candidates (blue; the scored one bold), agents now (dark) and at future keyframes (light "
          "red).</figcaption></figure>",
          bev, token, HtmlEscape(token), scene.candidates.size());
      if (clips.has_cameras && !o.dataroot.empty() && !clips.cam_front_path[row].empty()) {
        viz::CameraOverlay ov;
        ov.image_path = (fs::path(o.dataroot) / clips.cam_front_path[row]).string();
        ov.intrinsic = clips.cam_front_intrinsic.data() + row * 9;
        ov.extrinsic = clips.cam_front_extrinsic.data() + row * 7;
        ov.gt_xy = scene.gt_xy;
        const double* p = focus.Trajectory(i, sets);
        ov.pred_xy.assign(p, p + kValuesPerCandidate);
        ov.title = fmt::format("CAM_FRONT {}: {} ({})", ShortToken(token), focus.name, focus.selection);
        if (auto it = reasons.find(token); it != reasons.end()) ov.text = it->second;
        const std::string cam = "cam_" + tag + ".png";
        Status st = viz::WriteCameraOverlay((fs::path(o.out_dir) / cam).string(), ov);
        if (st.ok()) {
          ++overlays;
          fig += fmt::format(
              "<figure><img src=\"{}\" alt=\"CAM_FRONT {}\"><figcaption>CAM_FRONT with ground truth (green) and the "
              "scored trajectory (red) projected on the ground plane with the clip's calibration; the Navigator's "
              "reasoning beside it.</figcaption></figure>",
              cam, token);
        } else if (st.code() == StatusCode::kNotFound) {
          log::Info("no camera overlay for {}: {}", token, st.message());
        } else {
          return st;
        }
      }
      figure_html.push_back("<div class=\"sample\">" + fig + "</div>");
    }
    if (!picks.empty()) {
      const int64_t i = picks.front();
      const int64_t row = focus.clip_rows[i];
      viz::GlbClip g;
      g.name = clips.tokens[row];
      g.gt_xy.assign(clips.gt(row), clips.gt(row) + kValuesPerCandidate);
      if (focus.pred_set >= 0) {
        const PredictionSet& set = sets[focus.pred_set];
        const int64_t pr = focus.pred_rows[i];
        for (int c = 0; c < set.num_candidates[pr]; ++c) {
          const double* p = set.candidates(pr) + static_cast<int64_t>(c) * kValuesPerCandidate;
          g.candidates.emplace_back(p, p + kValuesPerCandidate);
        }
      } else {
        const double* p = focus.Trajectory(i, sets);
        g.candidates.emplace_back(p, p + kValuesPerCandidate);
      }
      g.selected = focus.scores[i].selected;
      g.future_agents = true;
      if (clips.has_agents) {
        for (int64_t a = clips.agent_offsets[row]; a < clips.agent_offsets[row + 1]; ++a) {
          const AgentBox& ab = clips.agents[a];
          g.agents.push_back({ab.box.cx, ab.box.cy, ab.z, ab.box.length, ab.box.width, ab.height, ab.box.yaw, ab.frame});
        }
      }
      const std::string glb = "clip_" + ShortToken(g.name) + ".glb";
      RETURN_IF_ERROR(viz::ExportClipGlb((fs::path(o.out_dir) / glb).string(), g));
      figure_html.push_back(fmt::format(
          "<p>3D view of clip <code>{}</code> (glTF 2 binary: ego trajectory, candidates, agent boxes): <a "
          "href=\"{}\">{}</a></p>",
          HtmlEscape(g.name), glb, glb));
    }
    log::Info("figures: {} samples, {} camera overlays", picks.size(), overlays);
  }

  // ---- index.html ----
  {
    std::string h;
    h += "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>eval-l2 report</title>\n<style>"
         "body{font-family:sans-serif;margin:24px;color:#222;background:#fff}table{border-collapse:collapse;margin:8px 0 "
         "20px}td,th{border:1px solid #bbb;padding:4px 8px;text-align:right}th{background:#eef}td:first-child,td:nth-"
         "child(2){text-align:left}figure{display:inline-block;margin:8px;vertical-align:top}img{max-width:100%;border:"
         "1px solid #ccc}.sample{border-top:1px solid #ddd;padding-top:8px}.note{color:#555;max-width:1100px}"
         "</style></head><body>\n";
    h += "<h1>eval-l2 report</h1>\n";
    h += fmt::format("<p class=\"note\">Clips <code>{}</code>: {} rows. {}</p>\n", HtmlEscape(o.clips_path),
                     clips.num_rows, HtmlEscape(kProtocol));
    auto table = [&](const char* title, int m1, int m2, int m3, int mavg) {
      std::string t = fmt::format("<h2>{}</h2>\n<table><tr><th>Method</th><th>Selection</th><th>L2 1s (m)</th><th>2s</"
                                  "th><th>3s</th><th>Avg.</th><th>Avg. 95 % CI</th><th>n</th></tr>\n",
                                  title);
      for (const Entry& e : entries) {
        const Summary& s = e.summary;
        auto v = [&](int m) { return s.n ? Fmt(s.mean[m]) : std::string("—"); };
        t += fmt::format("<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></"
                         "tr>\n",
                         HtmlEscape(e.name), e.selection, v(m1), v(m2), v(m3), v(mavg),
                         s.n ? fmt::format("[{}, {}]", Fmt(e.ci[mavg].lo), Fmt(e.ci[mavg].hi)) : "—", s.n);
      }
      return t + "</table>\n";
    };
    h += table("L2 at time t (UniAD / NaviDriveVLM convention)", kAtTime1s, kAtTime2s, kAtTime3s, kAtTimeAvg);
    h += table("L2 averaged up to t (ST-P3 / VAD convention)", kAveraged1s, kAveraged2s, kAveraged3s, kAveragedAvg);
    h += "<h2>Long horizon</h2>\n<table><tr><th>Method</th><th>Selection</th><th>L2 6s (m)</th><th>ADE (m)</th><th>FDE "
         "(m)</th><th>Failure rate</th><th>n</th></tr>\n";
    for (const Entry& e : entries) {
      const Summary& s = e.summary;
      auto v = [&](int m) { return s.n ? Fmt(s.mean[m]) : std::string("—"); };
      h += fmt::format("<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
                       HtmlEscape(e.name), e.selection, v(kAtTime6s), v(kAde), v(kFde),
                       s.n ? Fmt(100 * s.mean[kFailure], 1) + " %" : "—", s.n);
    }
    h += "</table>\n";
    if (clips.has_agents) {
      h += "<h2>Collision rate</h2>\n<p class=\"note\">" + HtmlEscape(kCollisionProtocol) +
           "</p>\n<table><tr><th>Method</th><th>Selection</th><th>at-time 1s</th><th>2s</th><th>3s</th><th>averaged "
           "1s</th><th>2s</th><th>3s</th></tr>\n";
      for (const Entry& e : entries) {
        const CollisionSummary& c = e.collision_summary;
        h += fmt::format("<tr><td>{}</td><td>{}</td>", HtmlEscape(e.name), e.selection);
        for (int h2 = 0; h2 < 3; ++h2) h += "<td>" + Fmt(100 * c.AtTime(kHorizonIndex[h2]), 2) + " %</td>";
        for (int h2 = 0; h2 < 3; ++h2) h += "<td>" + Fmt(100 * c.Averaged(kHorizonIndex[h2]), 2) + " %</td>";
        h += "</tr>\n";
      }
      h += "</table>\n";
    }
    if (!sets.empty()) {
      h += "<h2>Bad input (excluded)</h2>\n<table><tr><th>Predictions</th><th>rows</th><th>scored</th><th>excluded</"
           "th><th>by reason</th></tr>\n";
      for (const PredictionSet& s : sets) {
        std::string rs;
        for (const auto& [r, n] : s.bad.excluded) rs += fmt::format("{}{}: {}", rs.empty() ? "" : ", ", r, n);
        h += fmt::format("<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n", HtmlEscape(s.name),
                         s.bad.rows_total, s.bad.rows_scored, s.bad.total_excluded(), rs.empty() ? "none" : rs);
      }
      h += "</table>\n";
    }
    if (!pair_rows.empty()) {
      h += "<h2>Paired comparisons</h2>\n<table><tr><th>a</th><th>b</th><th>n</th><th>Δ at-time Avg. (m)</th><th>95 % "
           "CI</th><th>p</th></tr>\n";
      for (const PairRow& p : pair_rows) {
        h += fmt::format("<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>[{}, {}]</td><td>{}</td></tr>\n",
                         HtmlEscape(p.a), HtmlEscape(p.b), p.at_avg.n, Fmt(p.at_avg.mean_diff), Fmt(p.at_avg.ci.lo),
                         Fmt(p.at_avg.ci.hi), Fmt(p.at_avg.p_value, 4));
      }
      h += "</table>\n";
    }
    if (!figure_html.empty()) {
      h += "<h2>Figures</h2>\n";
      for (const std::string& f : figure_html) h += f + "\n";
    }
    h += "<p class=\"note\">Also here: <a href=\"metrics.json\">metrics.json</a>, <a href=\"report.json\">report.json</a> "
         "(CIs, per-scene and per-command breakdowns), <a href=\"report.md\">report.md</a>, per_clip.arrow.</p>\n";
    h += "</body></html>\n";
    RETURN_IF_ERROR(WriteFileAtomic((fs::path(o.out_dir) / "index.html").string(), h));
  }

  for (const Entry& e : entries) {
    const Summary& s = e.summary;
    log::Info("{:<24} {:<14} n={:<6} at-time L2 1/2/3/6 s = {} / {} / {} / {} m, averaged 1/2/3 s = {} / {} / {} m, "
              "ADE {} FDE {} failure {}",
              e.name, e.selection, s.n, Fmt(s.mean[kAtTime1s]), Fmt(s.mean[kAtTime2s]), Fmt(s.mean[kAtTime3s]),
              Fmt(s.mean[kAtTime6s]), Fmt(s.mean[kAveraged1s]), Fmt(s.mean[kAveraged2s]), Fmt(s.mean[kAveraged3s]),
              Fmt(s.mean[kAde]), Fmt(s.mean[kFde]), Fmt(s.mean[kFailure]));
  }
  log::Info("wrote report to {}", o.out_dir);
  if (result) {
    result->entries.clear();
    for (const Entry& e : entries) result->entries.push_back({e.name, e.selection, e.summary});
    result->rows_excluded = 0;
    for (const PredictionSet& s : sets) result->rows_excluded += s.bad.total_excluded();
  }
  return Status::Ok();
}

}  // namespace navidrive::eval
