// The sanity verdict of eval-l2 (internal/report_model.h): every model entry against cv.
#include <fmt/format.h>

#include "eval/internal/report_model.h"
#include "eval/internal/report_text.h"

namespace navidrive::eval {

std::string_view SanityVerdictName(SanityVerdict v) {
  switch (v) {
    case SanityVerdict::kOk: return "ok";
    case SanityVerdict::kWorseThanCv: return "worse_than_cv";
    case SanityVerdict::kNotChecked: return "not_checked";
  }
  return "not_checked";
}

namespace {

// Each entry's mean at-time Avg. over the clips both scored, summed in each one's own order (so
// that on the same clips it is the entry's summary mean, bit for bit).
void CompareOnCommonClips(const Entry& model, const Entry& cv, SanityRow* row) {
  double sum_model = 0, sum_cv = 0;
  int64_t n = 0;
  for (size_t i = 0; i < model.clip_rows.size(); ++i) {
    if (!cv.index_of_clip.count(model.clip_rows[i])) continue;
    sum_model += model.metrics[i][kAtTimeAvg];
    ++n;
  }
  for (size_t i = 0; i < cv.clip_rows.size(); ++i) {
    if (model.index_of_clip.count(cv.clip_rows[i])) sum_cv += cv.metrics[i][kAtTimeAvg];
  }
  row->common_n = n;
  if (n == 0) return;
  row->model_avg_m = sum_model / static_cast<double>(n);
  row->cv_avg_m = sum_cv / static_cast<double>(n);
}

}  // namespace

SanityCheck CheckSanity(const std::vector<Entry>& entries) {
  SanityCheck check;
  const std::string cv_name(BaselineName(Baseline::kConstantVelocity));
  for (size_t i = 0; i < entries.size(); ++i) {
    if (entries[i].is_baseline && entries[i].name == cv_name) check.cv_entry = i;
  }
  for (size_t i = 0; i < entries.size(); ++i) {
    if (entries[i].is_baseline) continue;
    SanityRow row;
    row.entry = i;
    if (!check.cv_entry) {
      row.why_not_checked = "cv is not among the baselines (--baseline)";
    } else if (entries[*check.cv_entry].summary.n == 0) {
      row.why_not_checked = "cv scored no clip";
    } else if (entries[i].summary.n == 0) {
      row.why_not_checked = "the entry scored no clip";
    } else {
      CompareOnCommonClips(entries[i], entries[*check.cv_entry], &row);
      if (row.common_n == 0) {
        row.why_not_checked = "the entry and cv scored no clip in common";
      } else {
        // Strictly worse: a model that ties the floor is not flagged.
        row.verdict = row.model_avg_m > row.cv_avg_m ? SanityVerdict::kWorseThanCv : SanityVerdict::kOk;
      }
    }
    check.rows.push_back(std::move(row));
  }
  return check;
}

std::string SanityWarning(const ReportModel& model, const SanityRow& row) {
  const Entry& e = model.entries[row.entry];
  const Entry& cv = model.entries[*model.sanity.cv_entry];
  const bool same_clips = row.common_n == e.summary.n && row.common_n == cv.summary.n;
  return fmt::format(
      "`{}` ({}) is worse than constant velocity on the headline at-time Avg. L2 (mean of 1/2/3 s): {} m against "
      "{} m for `{}`{}.",
      e.name, e.selection_label, Fmt(row.model_avg_m), Fmt(row.cv_avg_m), cv.name,
      same_clips ? "" : fmt::format(", on the {} clips both scored", row.common_n));
}

}  // namespace navidrive::eval
