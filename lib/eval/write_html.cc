// index.html: the same sections as report.md, then the figures, on one page.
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
    "</style></head><body>\n";

std::string FigureHtml(const Figure& f) {
  return fmt::format("<figure><img src=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>", HtmlEscape(f.file),
                     HtmlEscape(f.alt), HtmlParagraphText(f.caption));
}

std::string FiguresHtml(const FigureIndex& figures) {
  if (figures.blocks.empty() && figures.glb_file.empty()) return "";
  std::string h = "<h2>Figures</h2>\n";
  for (const FigureBlock& b : figures.blocks) {
    std::string block;
    for (const Figure& f : b.figures) block += FigureHtml(f);
    h += (b.is_sample ? "<div class=\"sample\">" + block + "</div>" : block) + "\n";
  }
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
  for (const Section& s : sections) h += RenderHtml(s);
  h += FiguresHtml(figures);
  h += "<p class=\"note\">Also here: <a href=\"metrics.json\">metrics.json</a>, <a href=\"report.json\">report.json</a> "
       "(CIs, per-scene and per-command breakdowns), <a href=\"report.md\">report.md</a>, per_clip.arrow.</p>\n";
  h += "</body></html>\n";
  return WriteFileAtomic((std::filesystem::path(o.out_dir) / "index.html").string(), h);
}

}  // namespace navidrive::eval
