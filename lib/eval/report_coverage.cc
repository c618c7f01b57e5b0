// The report's coverage notes (internal/report_model.h): what a reader of the tables would
// otherwise miss. Each table row is over its entry's own clips; these notes say when that makes
// rows incomparable, and a 3 s planner's rows say "—" beyond 3 s for a reason given here.
#include <algorithm>
#include <iterator>

#include <fmt/format.h>

#include "eval/internal/report_model.h"

namespace navidrive::eval {

namespace {

constexpr double kLowCoverage = 0.9;

std::vector<int64_t> SortedRows(const Entry& e) {
  std::vector<int64_t> rows = e.clip_rows;
  std::sort(rows.begin(), rows.end());
  return rows;
}

// "`a` n = 300, `cv` n = 2,399" over the headline entries.
std::string CountList(const ReportModel& model) {
  std::string text;
  for (size_t h : model.headline) {
    text += fmt::format("{}`{}` n = {}", text.empty() ? "" : ", ", model.entries[h].name, model.entries[h].summary.n);
  }
  return text;
}

}  // namespace

Status CheckCommonClips(const ReportModel& model) {
  std::vector<size_t> scored;  // an entry that scored nothing (a baseline without ego state) is said so elsewhere
  for (size_t h : model.headline) {
    if (model.entries[h].summary.n > 0) scored.push_back(h);
  }
  if (scored.size() < 2) return Status::Ok();
  std::vector<int64_t> common = SortedRows(model.entries[scored[0]]);
  for (size_t x = 1; x < scored.size() && !common.empty(); ++x) {
    const std::vector<int64_t> rows = SortedRows(model.entries[scored[x]]);
    std::vector<int64_t> both;
    std::set_intersection(common.begin(), common.end(), rows.begin(), rows.end(), std::back_inserter(both));
    common = std::move(both);
  }
  if (!common.empty()) return Status::Ok();
  return Status::InvalidData("the entries share no clip ({}): no comparison between them is possible",
                             CountList(model));
}

std::vector<std::string> CoverageNotes(const ReportModel& model) {
  std::vector<std::string> notes;
  const ClipTable& clips = model.inputs.clips;
  if (clips.keyframe_protocol) {
    notes.push_back(fmt::format(
        "The clips follow the keyframe protocol of the nuScenes planning tables (nusc-slice --protocol keyframe): "
        "every entry is scored at 1 / 2 / 3 s in both conventions on the {} of {} samples that hold {} s of "
        "future ({} left out, as VAD and ST-P3 leave them out); the 6 s, ADE, FDE and failure figures are —. "
        "metrics.json's at_time_uniad has the at-time L2 by UniAD's rule: over every sample, a step it does not "
        "hold counting as zero error.",
        clips.num_rows - clips.short_future, clips.num_rows, clips.horizon_waypoints * kStepS, clips.short_future));
  }
  for (const PredictionSet& s : model.inputs.sets) {
    if (s.num_waypoints == kNumFuture || s.bad.rows_scored == 0 || clips.keyframe_protocol) continue;
    notes.push_back(fmt::format(
        "`{}` predicts {} s ({} waypoints): it is scored at 1 / 2 / 3 s in both conventions; its 6 s, ADE, FDE and "
        "failure figures are — and its collision rate ends at 3 s.",
        s.name, s.num_waypoints / 2, s.num_waypoints));
  }
  const int64_t scorable = clips.num_rows - model.gt_non_finite - clips.short_future;
  for (size_t h : model.headline) {
    const Entry& e = model.entries[h];
    if (scorable == 0 || e.summary.n >= kLowCoverage * static_cast<double>(scorable)) continue;
    notes.push_back(fmt::format("`{}` scored {} of the {} clips ({:.1f} %): its figures are over those clips only.",
                                e.name, e.summary.n, scorable, 100.0 * static_cast<double>(e.summary.n) / scorable));
  }
  bool same = true;  // over the entries that scored clips (one that scored none says so above)
  std::vector<int64_t> first;
  bool have_first = false;
  for (size_t h : model.headline) {
    if (model.entries[h].summary.n == 0) continue;
    std::vector<int64_t> rows = SortedRows(model.entries[h]);
    if (!have_first) {
      first = std::move(rows), have_first = true;
    } else {
      same = same && rows == first;
    }
  }
  if (!same) {
    notes.push_back(fmt::format(
        "The entries were scored on different clips ({}): each row of the L2 tables is over its own entry's clips, "
        "so rows are not comparable; the paired tables and the sanity verdict compare entries on the clips both "
        "scored.",
        CountList(model)));
  }
  return notes;
}

}  // namespace navidrive::eval
