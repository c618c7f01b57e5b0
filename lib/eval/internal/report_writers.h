// The writers of eval-l2's report directory, one file each; they only read the report model.
#pragma once

#include <string>
#include <vector>

#include "eval/internal/report_model.h"
#include "eval/internal/report_table.h"
#include "eval/report.h"
#include "util/status.h"

namespace navidrive::eval {

// metrics.json (the DESIGN.md keys) and report.json (everything else, each number labeled).
Status WriteMetricsJson(const ReportModel& model, const EvalOptions& options);
Status WriteReportJson(const ReportModel& model, const EvalOptions& options);

// per_clip.arrow: the declared metrics shard, one row per (entry, scored clip).
Status WritePerClip(const ReportModel& model, const EvalOptions& options);

// report.md: the sections in the paper's layout.
Status WriteMarkdown(const std::vector<Section>& sections, const ReportModel& model, const EvalOptions& options);

// What the figures writer drew, for the HTML page to show. Captions are plain text where `code`
// marks code.
struct Figure {
  std::string file;  // relative to the report directory
  std::string alt;
  std::string caption;
};
struct FigureBlock {
  std::vector<Figure> figures;
  bool is_sample = false;  // one sample clip's figures, shown together
};
struct FigureIndex {
  std::vector<FigureBlock> blocks;
  std::string glb_file;  // "" when no 3D view was exported
  std::string glb_clip;  // its clip's token
};

// l2_vs_horizon.png, per_command.png (with commands), the sample clips' BEV and camera figures
// and the first sample's .glb. Nothing when options.figures is false.
Result<FigureIndex> WriteFigures(const ReportModel& model, const EvalOptions& options);

// The terminal summary (eval-l2 --summary): the headline L2 table of every entry in both
// conventions, the sanity verdict and the path of index.html under `report_dir`.
std::string SummaryText(const ReportModel& model, const EvalOptions& options, const std::string& report_dir);

// index.html: the sections, then the figures.
Status WriteHtml(const std::vector<Section>& sections, const FigureIndex& figures, const ReportModel& model,
                 const EvalOptions& options);

}  // namespace navidrive::eval
