// The terminal summary of a report: the headline L2 of every entry in both conventions, the sanity
// verdict and where the page is. Rendered from the same table model as report.md and index.html.
#include <filesystem>

#include <fmt/core.h>

#include "eval/internal/report_table.h"
#include "eval/internal/report_text.h"
#include "eval/internal/report_writers.h"

namespace navidrive::eval {

namespace {

std::string SanityLines(const ReportModel& model) {
  const SanityCheck& check = model.sanity;
  if (check.rows.empty()) return "";
  std::string text;
  size_t worse = 0, unchecked = 0;
  for (const SanityRow& row : check.rows) {
    if (row.verdict == SanityVerdict::kWorseThanCv) {
      text += "Warning: " + SanityWarning(model, row) + "\n";
      ++worse;
    }
    unchecked += row.verdict == SanityVerdict::kNotChecked;
  }
  if (unchecked == check.rows.size()) return "Sanity: not checked (" + check.rows.front().why_not_checked + ").\n";
  if (worse == 0) {
    text += fmt::format("Sanity: every model entry{} beats constant velocity on the at-time Avg.{}\n",
                        unchecked ? " that scored a clip" : "",
                        model.coverage_notes.empty() ? "" : " (each on the clips it and cv both scored)");
  }
  return text;
}

}  // namespace

std::string SummaryText(const ReportModel& model, const EvalOptions& o, const std::string& report_dir) {
  std::string text = fmt::format("eval-l2: {} clips of {}; L2 (m), at time t and averaged up to t\n",
                                 model.inputs.clips.num_rows, o.clips_path);
  text += RenderText(SummarySection(model));
  for (const std::string& note : model.coverage_notes) text += "Note: " + note + "\n";
  text += SanityLines(model);
  text += "Report: " + (std::filesystem::path(report_dir) / "index.html").string() + "\n";
  return text;
}

}  // namespace navidrive::eval
