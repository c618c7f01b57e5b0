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
      // Strictly worse: a model that ties the floor is not flagged.
      const bool worse = entries[i].summary.mean[kAtTimeAvg] > entries[*check.cv_entry].summary.mean[kAtTimeAvg];
      row.verdict = worse ? SanityVerdict::kWorseThanCv : SanityVerdict::kOk;
    }
    check.rows.push_back(std::move(row));
  }
  return check;
}

std::string SanityWarning(const ReportModel& model, const SanityRow& row) {
  const Entry& e = model.entries[row.entry];
  const Entry& cv = model.entries[*model.sanity.cv_entry];
  return fmt::format(
      "`{}` ({}) is worse than constant velocity on the headline at-time Avg. L2 (mean of 1/2/3 s): {} m against "
      "{} m for `{}`.",
      e.name, e.selection_label, Fmt(e.summary.mean[kAtTimeAvg]), Fmt(cv.summary.mean[kAtTimeAvg]), cv.name);
}

}  // namespace navidrive::eval
