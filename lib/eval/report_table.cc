// Rendering of the report's sections (internal/report_table.h) as Markdown and as HTML, and the
// text helpers the writers share.
#include "eval/internal/report_table.h"

#include <algorithm>

#include <fmt/core.h>

#include "eval/internal/report_text.h"

namespace navidrive::eval {

std::string Fmt(double v, int decimals) { return std::isfinite(v) ? fmt::format("{:.{}f}", v, decimals) : "—"; }

std::string ShortToken(const std::string& t) { return t.substr(0, std::min<size_t>(8, t.size())); }

std::string HtmlEscape(std::string_view s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string HtmlParagraphText(const std::string& text) {
  std::string out;
  bool in_code = false;
  size_t start = 0;
  for (size_t tick = text.find('`'); tick != std::string::npos; tick = text.find('`', start)) {
    out += HtmlEscape(std::string_view(text).substr(start, tick - start));
    out += in_code ? "</code>" : "<code>";
    in_code = !in_code;
    start = tick + 1;
  }
  out += HtmlEscape(std::string_view(text).substr(start));
  if (in_code) out += "</code>";
  return out;
}

namespace {

std::string MarkdownRow(const std::vector<std::string>& cells) {
  std::string line = "|";
  for (const std::string& c : cells) line += " " + c + " |";
  return line + "\n";
}

std::string HtmlRow(const std::vector<std::string>& cells, const char* tag) {
  std::string line = "<tr>";
  for (const std::string& c : cells) line += fmt::format("<{}>{}</{}>", tag, HtmlEscape(c), tag);
  return line + "</tr>\n";
}

// Terminal columns of UTF-8 text ("—" is one).
size_t TextWidth(const std::string& s) {
  size_t n = 0;
  for (unsigned char c : s) n += (c & 0xC0) != 0x80;
  return n;
}

std::string TextRow(const std::vector<std::string>& cells, const std::vector<size_t>& widths) {
  std::string line;
  for (size_t c = 0; c < cells.size(); ++c) {
    const std::string pad(widths[c] - TextWidth(cells[c]), ' ');
    if (c) line += "  ";
    line += c < 2 ? cells[c] + (c + 1 < cells.size() ? pad : "") : pad + cells[c];  // names left, numbers right
  }
  return line + "\n";
}

}  // namespace

std::string RenderText(const Section& s) {
  std::string text;
  if (!s.title.empty()) text += s.title + "\n";
  if (!s.intro.empty()) text += (s.is_warning ? "Warning: " : "") + s.intro + "\n";
  if (s.table) {
    std::vector<size_t> widths(s.table->columns.size(), 0);
    for (size_t c = 0; c < widths.size(); ++c) widths[c] = TextWidth(s.table->columns[c]);
    for (const auto& row : s.table->rows) {
      for (size_t c = 0; c < row.size() && c < widths.size(); ++c) widths[c] = std::max(widths[c], TextWidth(row[c]));
    }
    text += TextRow(s.table->columns, widths);
    for (const auto& row : s.table->rows) text += TextRow(row, widths);
  }
  if (!s.outro.empty()) text += s.outro + "\n";
  return text;
}

std::string RenderMarkdown(const Section& s) {
  std::string md;
  if (!s.title.empty()) md += "## " + s.title + "\n\n";
  if (!s.intro.empty()) md += (s.is_warning ? "**Warning:** " : "") + s.intro + "\n\n";
  if (s.table) {
    md += MarkdownRow(s.table->columns) + "|";
    for (size_t c = 0; c < s.table->columns.size(); ++c) md += "---|";
    md += "\n";
    for (const auto& row : s.table->rows) md += MarkdownRow(row);
    md += "\n";
  }
  if (!s.outro.empty()) md += s.outro + "\n\n";
  return md;
}

std::string RenderHtml(const Section& s) {
  std::string h;
  if (!s.title.empty()) h += "<h2>" + HtmlEscape(s.title) + "</h2>\n";
  if (!s.intro.empty()) {
    h += s.is_warning ? "<p class=\"warning\"><strong>Warning:</strong> " : "<p class=\"note\">";
    h += HtmlParagraphText(s.intro) + "</p>\n";
  }
  if (s.table) {
    h += "<table>" + HtmlRow(s.table->columns, "th");
    for (const auto& row : s.table->rows) h += HtmlRow(row, "td");
    h += "</table>\n";
  }
  if (!s.outro.empty()) h += "<p class=\"note\">" + HtmlParagraphText(s.outro) + "</p>\n";
  return h;
}

}  // namespace navidrive::eval
