// report.md: a preamble, the report's sections in the paper's layout, and where the rest is.
#include <filesystem>

#include <fmt/core.h>

#include "eval/internal/report_text.h"
#include "eval/internal/report_writers.h"
#include "util/file.h"

namespace navidrive::eval {

Status WriteMarkdown(const std::vector<Section>& sections, const ReportModel& model, const EvalOptions& o) {
  std::string md = "# eval-l2 report\n\n";
  md += fmt::format("Clips: `{}` ({} rows). Failure threshold {} m. 95 % CIs: percentile bootstrap over clips, "
                    "{} resamples, seed {}.\n\n",
                    o.clips_path, model.inputs.clips.num_rows, o.failure_threshold_m, o.bootstrap_resamples, o.seed);
  md += "Protocol: " + std::string(kProtocol) + "\n\n";
  for (const Section& s : sections) md += RenderMarkdown(s);
  md += "Per-scene breakdowns, CIs of every metric and the exclusion examples are in `report.json`; per-clip errors in "
        "`per_clip.arrow`.\n";
  return WriteFileAtomic((std::filesystem::path(o.out_dir) / "report.md").string(), md);
}

}  // namespace navidrive::eval
