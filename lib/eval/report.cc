// RunEval: load the shards, score them into the report model, write each output.
#include "eval/report.h"

#include <filesystem>
#include <map>

#include "eval/internal/report_dir.h"
#include "eval/internal/report_model.h"
#include "eval/internal/report_text.h"
#include "eval/internal/report_writers.h"
#include "util/logging.h"

namespace navidrive::eval {

namespace fs = std::filesystem;

namespace {

// metrics.json and report.json are keyed by entry name: two entries of one name would be one.
Status CheckNamesDistinct(const EvalOptions& o) {
  std::map<std::string, size_t> first_of;
  for (size_t p = 0; p < o.predictions_paths.size(); ++p) {
    const std::string name = o.PredictionName(p);
    const auto [it, fresh] = first_of.emplace(name, p);
    if (!fresh) {
      return Status::InvalidArgument("--predictions {} and {} are both named '{}'{}: give each its own --name",
                                     o.predictions_paths[it->second], o.predictions_paths[p], name,
                                     o.names.empty() ? " (the file stem)" : "");
    }
    for (Baseline b : o.baselines) {
      if (name == BaselineName(b)) {
        return Status::InvalidArgument("--predictions {} is named '{}', as the baseline is: give it another --name",
                                       o.predictions_paths[p], name);
      }
    }
  }
  return Status::Ok();
}

}  // namespace

std::string EvalOptions::PredictionName(size_t p) const {
  return names.empty() ? fs::path(predictions_paths[p]).stem().string() : names[p];
}

Status EvalOptions::Check() const {
  if (clips_path.empty()) return Status::InvalidArgument("--clips is required");
  if (out_dir.empty()) return Status::InvalidArgument("--out (report directory) is required");
  if (!names.empty() && names.size() != predictions_paths.size()) {
    return Status::InvalidArgument("--name given {} times for {} --predictions", names.size(),
                                   predictions_paths.size());
  }
  for (const std::string& name : names) {
    if (name.find_first_not_of(" \t") == std::string::npos) {
      return Status::InvalidArgument("--name '{}': a model's name is the row label of every table: give some text",
                                     name);
    }
  }
  if (min_by == Selection::kSingle) return Status::InvalidArgument("--min-by must be ade or fde");
  if (k < 0) return Status::InvalidArgument("--k must be >= 0");
  if (!(failure_threshold_m > 0)) return Status::InvalidArgument("--failure-threshold-m must be > 0");
  NAVI_RETURN_IF_ERROR(plausible.Check());
  if (bootstrap_resamples < 0) return Status::InvalidArgument("--bootstrap must be >= 0");
  if (num_samples < 0) return Status::InvalidArgument("--samples must be >= 0");
  if (predictions_paths.empty() && baselines.empty()) {
    return Status::InvalidArgument("nothing to score: give --predictions or a --baseline");
  }
  return CheckNamesDistinct(*this);
}

namespace {

// A commands shard of another run matches no clip, or few: its breakdown would be all
// "(no command)". Under half the clips matched is refused; a partial shard is said.
Status CheckCommandsMatch(const ClipTable& clips, const std::unordered_map<std::string, std::string>& commands,
                          const std::string& path) {
  int64_t matched = 0;
  for (const std::string& t : clips.tokens) matched += commands.count(t) > 0;
  if (2 * matched < clips.num_rows) {
    return Status::InvalidData(
        "--commands {}: {} of the {} clips of {} have a command, fewer than half: is it a shard of another run?", path,
        matched, clips.num_rows, clips.path);
  }
  if (matched < clips.num_rows) {
    log::Warn("--commands {}: {} of the {} clips have no command: their breakdown row is \"(no command)\"", path,
              clips.num_rows - matched, clips.num_rows);
  }
  return Status::Ok();
}

// A shard with K > 1 adds NAME.single, which another shard may be named already.
Status CheckEntryNamesDistinct(const ReportInputs& in) {
  std::map<std::string, std::string> path_of;
  for (const PredictionSet& s : in.sets) path_of.emplace(s.name, s.path);
  for (const PredictionSet& s : in.sets) {
    if (s.k <= 1) continue;
    auto it = path_of.find(s.name + ".single");
    if (it == path_of.end()) continue;
    return Status::InvalidArgument(
        "--predictions {} has K = {}, so its first candidate is the entry '{}', the name of --predictions {}: give "
        "another --name",
        s.path, s.k, it->first, it->second);
  }
  return Status::Ok();
}

// A shard of which no row scores is an error, not a report of nulls: the reasons and the first
// rows say what is wrong with it.
Status CheckSomethingScored(const PredictionSet& set) {
  if (set.bad.rows_scored > 0) return Status::Ok();
  std::string reasons;
  for (const auto& [reason, n] : set.bad.excluded) reasons += fmt::format("{}{} {}", reasons.empty() ? "" : ", ", n, reason);
  std::string examples;
  for (size_t i = 0; i < std::min<size_t>(set.bad.examples.size(), 3); ++i) examples += "\n  " + set.bad.examples[i];
  return Status::InvalidData("{}: none of its {} rows could be scored ({}){}", set.path, set.bad.rows_total,
                             reasons.empty() ? "no rows" : reasons, examples);
}

Result<ReportInputs> LoadReportInputs(const EvalOptions& o) {
  ReportInputs in;
  NAVI_ASSIGN_OR_RETURN(in.clips, LoadClips(o.clips_path, o.plausible));
  log::Info("clips: {} rows from {}{}{}", in.clips.num_rows, o.clips_path, in.clips.has_agents ? ", with agents" : "",
            in.clips.has_cameras ? ", with cameras" : "");
  if (!o.commands_path.empty()) {
    NAVI_ASSIGN_OR_RETURN(in.commands, LoadTokenStrings(o.commands_path, "commands", "command"));
    NAVI_RETURN_IF_ERROR(CheckCommandsMatch(in.clips, in.commands, o.commands_path));
  }
  if (!o.reasons_path.empty()) {
    NAVI_ASSIGN_OR_RETURN(in.reasons, LoadTokenStrings(o.reasons_path, "reasons", "text"));
  }
  LoadPredictionOptions lo;
  lo.k = o.k;
  lo.drop_invalid_candidates = o.drop_invalid_candidates;
  for (size_t p = 0; p < o.predictions_paths.size(); ++p) {
    const std::string& path = o.predictions_paths[p];
    NAVI_ASSIGN_OR_RETURN(PredictionSet set, LoadPredictions(path, o.PredictionName(p), in.clips, lo));
    log::Info("{}: {} rows, {} scored, {} excluded, K = {}", path, set.bad.rows_total, set.bad.rows_scored,
              set.bad.total_excluded(), set.k);
    for (const auto& [reason, n] : set.bad.excluded) log::Warn("{}: excluded {} rows: {}", set.name, n, reason);
    NAVI_RETURN_IF_ERROR(CheckSomethingScored(set));
    in.sets.push_back(std::move(set));
  }
  NAVI_RETURN_IF_ERROR(CheckEntryNamesDistinct(in));
  return in;
}

Status WriteReport(const ReportModel& model, const EvalOptions& o) {
  NAVI_RETURN_IF_ERROR(WriteMetricsJson(model, o));
  NAVI_RETURN_IF_ERROR(WriteReportJson(model, o));
  NAVI_RETURN_IF_ERROR(WritePerClip(model, o));
  const std::vector<Section> sections = ReportSections(model, o);
  NAVI_RETURN_IF_ERROR(WriteMarkdown(sections, model, o));
  NAVI_ASSIGN_OR_RETURN(const FigureIndex figures, WriteFigures(model, o));
  return WriteHtml(sections, figures, model, o);
}

void LogSummaries(const ReportModel& model) {
  for (const Entry& e : model.entries) {
    const Summary& s = e.summary;
    log::Info("{:<24} {:<14} n={:<6} at-time L2 1/2/3/6 s = {} / {} / {} / {} m, averaged 1/2/3 s = {} / {} / {} m, "
              "ADE {} FDE {} failure {}",
              e.name, e.selection_label, s.n, Fmt(s.mean[kAtTime1s]), Fmt(s.mean[kAtTime2s]), Fmt(s.mean[kAtTime3s]),
              Fmt(s.mean[kAtTime6s]), Fmt(s.mean[kAveraged1s]), Fmt(s.mean[kAveraged2s]), Fmt(s.mean[kAveraged3s]),
              Fmt(s.mean[kAde]), Fmt(s.mean[kFde]), Fmt(s.mean[kFailure]));
  }
}

EvalResult ResultOf(const ReportModel& model) {
  EvalResult result;
  for (const Entry& e : model.entries) {
    result.entries.push_back({e.name, e.selection_label, e.selection, e.is_baseline, e.summary});
  }
  for (const PredictionSet& s : model.inputs.sets) result.rows_excluded += s.bad.total_excluded();
  return result;
}

}  // namespace

Status RunEval(const EvalOptions& o, EvalResult* result) {
  NAVI_RETURN_IF_ERROR(o.Check());
  NAVI_RETURN_IF_ERROR(CheckReplaceableReportDir(o.out_dir));
  NAVI_ASSIGN_OR_RETURN(ReportInputs inputs, LoadReportInputs(o));
  const ReportModel model = ScoreReport(std::move(inputs), o);
  NAVI_RETURN_IF_ERROR(CheckCommonClips(model));
  // Written beside --out and renamed into place whole: a failed or killed run leaves no report.
  NAVI_ASSIGN_OR_RETURN(const auto dir, CreateReportDir(o.out_dir));
  EvalOptions in_temp = o;
  in_temp.out_dir = dir->path();
  NAVI_RETURN_IF_ERROR(WriteReport(model, in_temp));
  NAVI_RETURN_IF_ERROR(dir->Commit());
  LogSummaries(model);
  log::Info("wrote report to {}", o.out_dir);
  if (result) {
    *result = ResultOf(model);
    if (o.summary) result->summary = SummaryText(model, o, o.out_dir);
  }
  return Status::Ok();
}

}  // namespace navidrive::eval
