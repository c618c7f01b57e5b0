// index.html: the same sections as report.md on one page, the summary figures beside the headline
// table at the top, the sample clips' figures at the end.
#include <filesystem>

#include <fmt/core.h>

#include "eval/internal/report_text.h"
#include "eval/internal/report_writers.h"
#include "util/file.h"

namespace navidrive::eval {

namespace {

constexpr const char* kHead =
    "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>eval-l2 report</title>\n<style>"
    "body{font-family:sans-serif;margin:24px;color:#222;background:#fff}table{border-collapse:collapse;margin:8px 0 "
    "20px}td,th{border:1px solid #bbb;padding:4px 8px;text-align:right}th{background:#eef}td:first-child,td:nth-"
    "child(2){text-align:left}figure{display:inline-block;margin:8px;vertical-align:top}img{max-width:100%;border:"
    "1px solid #ccc}.sample{border-top:1px solid #ddd;padding-top:8px}.note{color:#555;max-width:1100px}"
    ".warning{color:#900;background:#fee;border:1px solid #c66;padding:6px 10px;max-width:1100px}"
    ".top{display:flex;flex-wrap:wrap;gap:16px;align-items:flex-start}.top figure{margin:0;flex:1 1 420px;max-width:640px}"
    "</style></head><body>\n";

std::string FigureHtml(const Figure& f) {
  return fmt::format("<figure><img src=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>", HtmlEscape(f.file),
                     HtmlEscape(f.alt), HtmlParagraphText(f.caption));
}

// The figures of the whole report (L2 against the horizon, per command).
std::string SummaryFiguresHtml(const FigureIndex& figures) {
  std::string h;
  for (const FigureBlock& b : figures.blocks) {
    if (b.is_sample) continue;
    for (const Figure& f : b.figures) h += FigureHtml(f);
  }
  return h;
}

// The sample clips' figures and the 3D view.
std::string SampleFiguresHtml(const FigureIndex& figures) {
  std::string h;
  for (const FigureBlock& b : figures.blocks) {
    if (!b.is_sample) continue;
    std::string block;
    for (const Figure& f : b.figures) block += FigureHtml(f);
    h += "<div class=\"sample\">" + block + "</div>\n";
  }
  if (h.empty() && figures.glb_file.empty()) return "";
  h = "<h2>Sample clips</h2>\n" + h;
  if (!figures.glb_file.empty()) {
    h += fmt::format(
        "<p>3D view of clip <code>{}</code> (glTF 2 binary: ego trajectory, candidates, agent boxes): <a "
        "href=\"{}\">{}</a></p>\n",
        HtmlEscape(figures.glb_clip), HtmlEscape(figures.glb_file), HtmlEscape(figures.glb_file));
  }
  return h;
}

}  // namespace

Status WriteHtml(const std::vector<Section>& sections, const FigureIndex& figures, const ReportModel& model,
                 const EvalOptions& o) {
  std::string h = kHead;
  h += "<h1>eval-l2 report</h1>\n";
  h += fmt::format("<p class=\"note\">Clips <code>{}</code>: {} rows. {}</p>\n", HtmlEscape(o.clips_path),
                   model.inputs.clips.num_rows, HtmlEscape(kProtocol));
  // The warnings, then the headline table with the summary figures beside it, then the rest.
  size_t i = 0;
  while (i < sections.size() && sections[i].is_warning) h += RenderHtml(sections[i++]);
  const std::string top_figures = SummaryFiguresHtml(figures);
  if (i < sections.size()) {
    h += top_figures.empty() ? RenderHtml(sections[i++])
                             : "<div class=\"top\"><div>" + RenderHtml(sections[i++]) + "</div>" + top_figures + "</div>\n";
  }
  for (; i < sections.size(); ++i) h += RenderHtml(sections[i]);
  h += SampleFiguresHtml(figures);
  h += "<p class=\"note\">Also here: <a href=\"metrics.json\">metrics.json</a>, <a href=\"report.json\">report.json</a> "
       "(CIs, per-scene and per-command breakdowns), <a href=\"report.md\">report.md</a>, per_clip.arrow.</p>\n";
  h += "</body></html>\n";
  return WriteFileAtomic((std::filesystem::path(o.out_dir) / "index.html").string(), h);
}

}  // namespace navidrive::eval
