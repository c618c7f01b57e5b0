// RunEval: load the shards, score them into the report model, write each output.
#include "eval/report.h"

#include <filesystem>

#include "eval/internal/report_model.h"
#include "eval/internal/report_text.h"
#include "eval/internal/report_writers.h"
#include "util/logging.h"

namespace navidrive::eval {

namespace fs = std::filesystem;

Status EvalOptions::Check() const {
  if (clips_path.empty()) return Status::InvalidArgument("--clips is required");
  if (out_dir.empty()) return Status::InvalidArgument("--out (report directory) is required");
  if (!names.empty() && names.size() != predictions_paths.size()) {
    return Status::InvalidArgument("--name given {} times for {} --predictions", names.size(),
                                   predictions_paths.size());
  }
  if (min_by == Selection::kSingle) return Status::InvalidArgument("--min-by must be ade or fde");
  if (k < 0) return Status::InvalidArgument("--k must be >= 0");
  if (!(failure_threshold_m > 0)) return Status::InvalidArgument("--failure-threshold-m must be > 0");
  if (bootstrap_resamples < 0) return Status::InvalidArgument("--bootstrap must be >= 0");
  if (num_samples < 0) return Status::InvalidArgument("--samples must be >= 0");
  if (predictions_paths.empty() && baselines.empty()) {
    return Status::InvalidArgument("nothing to score: give --predictions or a --baseline");
  }
  return Status::Ok();
}

namespace {

Result<ReportInputs> LoadReportInputs(const EvalOptions& o) {
  ReportInputs in;
  ASSIGN_OR_RETURN(in.clips, LoadClips(o.clips_path));
  log::Info("clips: {} rows from {}{}{}", in.clips.num_rows, o.clips_path, in.clips.has_agents ? ", with agents" : "",
            in.clips.has_cameras ? ", with cameras" : "");
  if (!o.commands_path.empty()) {
    ASSIGN_OR_RETURN(in.commands, LoadTokenStrings(o.commands_path, "commands", "command"));
  }
  if (!o.reasons_path.empty()) {
    ASSIGN_OR_RETURN(in.reasons, LoadTokenStrings(o.reasons_path, "reasons", "text"));
  }
  LoadPredictionOptions lo;
  lo.k = o.k;
  lo.drop_invalid_candidates = o.drop_invalid_candidates;
  for (size_t p = 0; p < o.predictions_paths.size(); ++p) {
    const std::string& path = o.predictions_paths[p];
    const std::string name = o.names.empty() ? fs::path(path).stem().string() : o.names[p];
    ASSIGN_OR_RETURN(PredictionSet set, LoadPredictions(path, name, in.clips, lo));
    log::Info("{}: {} rows, {} scored, {} excluded, K = {}", path, set.bad.rows_total, set.bad.rows_scored,
              set.bad.total_excluded(), set.k);
    for (const auto& [reason, n] : set.bad.excluded) log::Warn("{}: excluded {} rows: {}", name, n, reason);
    in.sets.push_back(std::move(set));
  }
  return in;
}

Status WriteReport(const ReportModel& model, const EvalOptions& o) {
  RETURN_IF_ERROR(WriteMetricsJson(model, o));
  RETURN_IF_ERROR(WriteReportJson(model, o));
  RETURN_IF_ERROR(WritePerClip(model, o));
  const std::vector<Section> sections = ReportSections(model, o);
  RETURN_IF_ERROR(WriteMarkdown(sections, model, o));
  ASSIGN_OR_RETURN(const FigureIndex figures, WriteFigures(model, o));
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
  RETURN_IF_ERROR(o.Check());
  std::error_code ec;
  fs::create_directories(o.out_dir, ec);
  if (ec) return Status::IOError("cannot create report directory {}: {}", o.out_dir, ec.message());
  ASSIGN_OR_RETURN(ReportInputs inputs, LoadReportInputs(o));
  const ReportModel model = ScoreReport(std::move(inputs), o);
  RETURN_IF_ERROR(WriteReport(model, o));
  LogSummaries(model);
  log::Info("wrote report to {}", o.out_dir);
  if (result) {
    *result = ResultOf(model);
    if (o.summary) result->summary = SummaryText(model, o, o.out_dir);
  }
  return Status::Ok();
}

}  // namespace navidrive::eval
