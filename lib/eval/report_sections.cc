// The report's sections built from the model: which tables there are, their columns and cells.
// report.md and index.html both render exactly these (report_table.cc).
#include <array>
#include <cmath>
#include <string_view>
#include <utility>

#include <fmt/format.h>

#include "eval/internal/report_table.h"
#include "eval/internal/report_text.h"

namespace navidrive::eval {

namespace {

std::string MetricCell(const MetricInfo& info, const Summary& s, int m) {
  if (!s.n) return "—";
  return info.is_rate ? Fmt(100 * s.mean[m], 1) + " %" : Fmt(s.mean[m]);
}

std::string CiCell(const MetricInfo& info, const Interval& ci) {
  if (info.is_rate) return fmt::format("[{}, {}] %", Fmt(100 * ci.lo, 1), Fmt(100 * ci.hi, 1));
  return fmt::format("[{}, {}]", Fmt(ci.lo), Fmt(ci.hi));
}

// A table of the metrics whose MetricInfo names `table`, one row per entry.
Section MetricSection(const ReportModel& model, MetricTable table, std::string title, bool nominal,
                      const EvalOptions& o) {
  Section sec;
  sec.title = std::move(title);
  Table t;
  t.columns = {"Method", "Selection"};
  std::vector<int> metrics;
  for (int m = 0; m < kNumMetrics; ++m) {
    const MetricInfo& info = GetMetricInfo(m);
    if (info.table != table) continue;
    metrics.push_back(m);
    t.columns.push_back(
        fmt::format(fmt::runtime(info.column), fmt::arg("threshold_m", Fmt(o.failure_threshold_m, 1))));
    if (info.ci_in_table) t.columns.push_back(std::string(info.column) + " 95 % CI");
  }
  t.columns.push_back("n");
  for (const Entry& e : model.entries) {
    const Summary& s = nominal ? e.nominal_summary : e.summary;
    const std::vector<Interval>& ci = nominal ? e.nominal_ci : e.ci;
    std::vector<std::string> row = {e.name, e.selection_label};
    for (int m : metrics) {
      const MetricInfo& info = GetMetricInfo(m);
      row.push_back(MetricCell(info, s, m));
      if (info.ci_in_table) row.push_back(s.n ? CiCell(info, ci[m]) : "—");
    }
    row.push_back(fmt::format("{}", s.n));
    t.rows.push_back(std::move(row));
  }
  sec.table = std::move(t);
  return sec;
}

Section NominalTimeSection(const ReportModel& model, const EvalOptions& o) {
  Section sec = MetricSection(model, MetricTable::kAtTime,
                              "L2 at time t against the truth at the nominal times (diagnostic)", true, o);
  const KeyframeTiming& kt = model.keyframe_timing;
  sec.outro = std::string(kNominalTimeProtocol) + " Mean |keyframe time - nominal time|: ";
  for (int h = 0; h < 3; ++h) {
    // Rounded first, as report.json stores it, so both say the same.
    const std::string v = kt.clips ? Fmt(Rounded(kt.mean_abs_offset_s[h])) : std::string("—");
    sec.outro += fmt::format("{}{} s at {} s", h ? ", " : "", v, h + 1);
  }
  sec.outro += ".";
  return sec;
}

Section CollisionSection(const ReportModel& model) {
  if (!model.inputs.clips.has_agents) {
    return {"", "Collision rate: not computed (the clips shard has no `agents` column).", std::nullopt, ""};
  }
  Section sec{"Collision rate (%)", "Protocol: " + std::string(kCollisionProtocol), Table{}, ""};
  sec.table->columns = {"Method", "Selection", "at-time 1s", "2s", "3s", "Avg.", "averaged 1s", "2s", "3s", "Avg."};
  for (const Entry& e : model.entries) {
    const CollisionSummary& c = e.collision_summary;
    double at[3], av[3];
    for (int h = 0; h < 3; ++h) {
      at[h] = 100 * c.AtTime(kHorizonIndex[h]);
      av[h] = 100 * c.Averaged(kHorizonIndex[h]);
    }
    sec.table->rows.push_back({e.name, e.selection_label, Fmt(at[0], 2), Fmt(at[1], 2), Fmt(at[2], 2),
                               Fmt((at[0] + at[1] + at[2]) / 3, 2), Fmt(av[0], 2), Fmt(av[1], 2), Fmt(av[2], 2),
                               Fmt((av[0] + av[1] + av[2]) / 3, 2)});
  }
  return sec;
}

// The comfort rate and progress with their CIs, each term's worst value, and the ground truth's
// own comfort rate as the reference row.
Section ComfortSection(const ReportModel& model, const EvalOptions& o) {
  Section sec = MetricSection(model, MetricTable::kComfort, "Comfort and progress (NAVSIM-style)", false, o);
  sec.intro = std::string("Protocol: ") + kComfortProtocol;
  Table& t = *sec.table;
  const std::string n_column = t.columns.back();
  t.columns.pop_back();
  t.columns.insert(t.columns.end(), {"worst lon. accel min / max (m/s²)", "lat. accel (m/s²)", "jerk (m/s³)",
                                     "lon. jerk (m/s³)", "yaw rate (rad/s)", "yaw accel (rad/s²)", n_column});
  for (size_t r = 0; r < model.entries.size(); ++r) {
    const auto worst = WorstComfort(model.entries[r].comfort);
    std::vector<std::string>& row = t.rows[r];
    const std::string n = row.back();
    row.pop_back();
    row.push_back(Fmt(worst[0], 2) + " / " + Fmt(worst[1], 2));
    for (int k = 2; k < kNumComfortTerms; ++k) row.push_back(Fmt(worst[k], 2));
    row.push_back(n);
  }
  const TruthComfort& truth = model.truth_comfort;
  sec.outro = fmt::format("Ground truth: {} of its {} clips are comfortable ({} %): the share a model's rate "
                          "compares with.",
                          truth.comfortable, truth.clips, Fmt(100 * truth.rate(), 1));
  return sec;
}

// "reason: n, reason: n", or "" when nothing was excluded.
std::string ReasonList(const std::map<std::string, int64_t>& excluded) {
  std::string text;
  for (const auto& [reason, n] : excluded) text += fmt::format("{}{}: {}", text.empty() ? "" : ", ", reason, n);
  return text;
}

Section BadInputSection(const ReportModel& model) {
  Section sec{"Bad input (excluded explicitly, never averaged in)", "", Table{}, ""};
  sec.table->columns = {"Predictions", "rows", "scored", "excluded", "by reason"};
  for (const PredictionSet& s : model.inputs.sets) {
    const std::string reasons = ReasonList(s.bad.excluded);
    sec.table->rows.push_back({s.name, fmt::format("{}", s.bad.rows_total), fmt::format("{}", s.bad.rows_scored),
                               fmt::format("{}", s.bad.total_excluded()), reasons.empty() ? "none" : reasons});
  }
  return sec;
}

Section PerCommandSection(const ReportModel& model) {
  Section sec{"Per command (at-time Avg. L2 of 1/2/3 s, m; n in parentheses)", "", Table{}, ""};
  Table& t = *sec.table;
  t.columns = {"Command"};
  std::map<std::string, int> commands;  // every command some headline entry scored, sorted
  for (size_t h : model.headline) {
    t.columns.push_back(model.entries[h].name);
    for (const auto& [command, unused] : model.entries[h].per_command) commands[command] += 1;
  }
  for (const auto& [command, unused] : commands) {
    std::vector<std::string> row = {command};
    for (size_t h : model.headline) {
      const Breakdown& groups = model.entries[h].per_command;
      auto it = groups.find(command);
      row.push_back(it == groups.end()
                        ? "—"
                        : fmt::format("{} ({})", Fmt(it->second.summary.mean[kAtTimeAvg]), it->second.summary.n));
    }
    t.rows.push_back(std::move(row));
  }
  return sec;
}

// One row per pair of `pairs`: per compared metric, Δ (a − b), its 95 % CI and p.
Section PairedSection(const ReportModel& model, const PairTable& pairs, std::string title, std::string intro) {
  Section sec{std::move(title), std::move(intro), Table{}, ""};
  sec.table->columns = {"a", "b", "n"};
  for (const PairedMetric& m : pairs.metrics) {
    sec.table->columns.insert(sec.table->columns.end(),
                              {fmt::format("Δ {} (m)", PairedText(m.metric).column), "95 % CI", "p"});
  }
  for (const PairRow& p : pairs.rows) {
    std::vector<std::string> row = {model.entries[p.a].name, model.entries[p.b].name,
                                    fmt::format("{}", p.diffs.empty() ? 0 : p.diffs[0].n)};
    for (const PairedComparison& c : p.diffs) {
      row.insert(row.end(), {Fmt(c.mean_diff), fmt::format("[{}, {}]", Fmt(c.ci.lo), Fmt(c.ci.hi)), Fmt(c.p_value, 4)});
    }
    sec.table->rows.push_back(std::move(row));
  }
  return sec;
}

constexpr const char* kPairedTitle = "(common tokens; a − b; paired bootstrap, two-sided p)";
constexpr const char* kSinglePairsIntro =
    "Every pair of the entries that score one trajectory per clip: each shard's `.single` (its first candidate), "
    "a one-candidate shard's entry and the baselines. Averaged Avg. (mean of the averaged L2 at 1/2/3 s) is the "
    "single trajectory's headline figure.";

// "L2 (m) 1s" -> "1s", "Avg." -> "Avg.": the horizon part of a column header.
std::string HorizonOf(std::string_view column) {
  const size_t space = column.rfind(' ');
  return std::string(space == std::string_view::npos ? column : column.substr(space + 1));
}

}  // namespace

Section SummarySection(const ReportModel& model) {
  Section sec;
  Table t;
  t.columns = {"Method", "Selection"};
  std::vector<int> metrics;
  for (const auto& [table, label] : {std::pair{MetricTable::kAtTime, "at-time "}, {MetricTable::kAveraged, "averaged "},
                                     {MetricTable::kComfort, ""}}) {
    bool first = true;
    for (int m = 0; m < kNumMetrics; ++m) {
      if (GetMetricInfo(m).table != table) continue;
      metrics.push_back(m);
      t.columns.push_back((first ? std::string(label) : std::string()) + HorizonOf(GetMetricInfo(m).column));
      first = false;
    }
  }
  t.columns.push_back("n");
  for (const Entry& e : model.entries) {
    std::vector<std::string> row = {e.name, e.selection_label};
    for (int m : metrics) row.push_back(MetricCell(GetMetricInfo(m), e.summary, m));
    row.push_back(fmt::format("{}", e.summary.n));
    t.rows.push_back(std::move(row));
  }
  sec.table = std::move(t);
  return sec;
}

std::vector<Section> ReportSections(const ReportModel& model, const EvalOptions& o) {
  std::vector<Section> s;
  for (const SanityRow& row : model.sanity.rows) {
    if (row.verdict == SanityVerdict::kWorseThanCv) s.push_back({"", SanityWarning(model, row), std::nullopt, "", true});
  }
  for (const std::string& note : model.coverage_notes) s.push_back({"", note, std::nullopt, "", true});
  s.push_back(MetricSection(model, MetricTable::kAtTime, "L2 at time t (UniAD / NaviDriveVLM convention)", false, o));
  s.push_back(MetricSection(model, MetricTable::kAveraged, "L2 averaged up to t (ST-P3 / VAD convention)", false, o));
  if (model.keyframe_timing.computed) s.push_back(NominalTimeSection(model, o));
  s.push_back(MetricSection(model, MetricTable::kLongHorizon, "Long horizon", false, o));
  s.push_back(ComfortSection(model, o));
  s.push_back(CollisionSection(model));
  if (!model.inputs.sets.empty()) s.push_back(BadInputSection(model));
  for (const Entry& e : model.entries) {
    if (e.excluded.empty()) continue;
    s.push_back({"", fmt::format("Baseline `{}` excluded clips: {}.", e.name, ReasonList(e.excluded)), std::nullopt, ""});
  }
  if (!model.inputs.commands.empty()) s.push_back(PerCommandSection(model));
  if (!model.pairs.rows.empty()) {
    s.push_back(PairedSection(model, model.pairs, fmt::format("Paired comparisons {}", kPairedTitle), ""));
  }
  if (!model.single_pairs.rows.empty()) {
    s.push_back(PairedSection(model, model.single_pairs,
                              fmt::format("Paired comparisons of single trajectories {}", kPairedTitle),
                              kSinglePairsIntro));
  }
  return s;
}

}  // namespace navidrive::eval
