#include "viz/plot.h"

#include <algorithm>
#include <cmath>

#include <fmt/core.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "util/file.h"

namespace navidrive::viz {

namespace {

const cv::Scalar kPalette[] = {
    {180, 119, 31}, {14, 127, 255}, {44, 160, 44}, {40, 39, 214}, {189, 103, 148},
    {75, 86, 140},  {194, 119, 227}, {127, 127, 127}, {34, 189, 188}, {207, 190, 23},
};
cv::Scalar Color(size_t i) { return kPalette[i % (sizeof(kPalette) / sizeof(kPalette[0]))]; }
const cv::Scalar kBlack(0, 0, 0), kGrey(200, 200, 200), kWhite(255, 255, 255);
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

Status WritePng(const std::string& path, const cv::Mat& img) {
  std::vector<uchar> buf;
  if (!cv::imencode(".png", img, buf)) return Status::IOError("{}: PNG encoding failed", path);
  return WriteFileAtomic(path, std::string_view(reinterpret_cast<const char*>(buf.data()), buf.size()));
}

void Text(cv::Mat& img, const std::string& s, cv::Point p, double scale = 0.45, cv::Scalar c = kBlack, int thick = 1) {
  cv::putText(img, s, p, kFont, scale, c, thick, cv::LINE_AA);
}
int TextWidth(const std::string& s, double scale = 0.45) {
  int base = 0;
  return cv::getTextSize(s, kFont, scale, 1, &base).width;
}

// A "nice" tick step for a range.
double NiceStep(double range, int target) {
  const double raw = range / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0}) {
    if (raw <= m * mag) return m * mag;
  }
  return 10 * mag;
}

struct Axes {
  cv::Rect area;
  double x0, x1, y0, y1;
  cv::Point2d Map(double x, double y) const {
    return {area.x + (x - x0) / (x1 - x0) * area.width, area.y + area.height - (y - y0) / (y1 - y0) * area.height};
  }
  cv::Point P(double x, double y) const {
    const cv::Point2d q = Map(x, y);
    return {static_cast<int>(std::lround(q.x)), static_cast<int>(std::lround(q.y))};
  }
};

void DrawFrame(cv::Mat& img, const Axes& ax, const std::string& title, const std::string& xl, const std::string& yl,
               bool x_ticks) {
  const double ys = NiceStep(ax.y1 - ax.y0, 6);
  for (double y = std::ceil(ax.y0 / ys) * ys; y <= ax.y1 + 1e-9; y += ys) {
    const cv::Point p = ax.P(ax.x0, y);
    cv::line(img, p, ax.P(ax.x1, y), kGrey, 1);
    const std::string s = TickLabel(y, ys);
    Text(img, s, {p.x - 8 - TextWidth(s, 0.4), p.y + 4}, 0.4);
  }
  if (x_ticks) {
    const double xs = NiceStep(ax.x1 - ax.x0, 8);
    for (double x = std::ceil(ax.x0 / xs) * xs; x <= ax.x1 + 1e-9; x += xs) {
      const cv::Point p = ax.P(x, ax.y0);
      cv::line(img, p, ax.P(x, ax.y1), kGrey, 1);
      const std::string s = TickLabel(x, xs);
      Text(img, s, {p.x - TextWidth(s, 0.4) / 2, p.y + 18}, 0.4);
    }
  }
  cv::rectangle(img, ax.area, kBlack, 1);
  Text(img, title, {ax.area.x, ax.area.y - 14}, 0.55, kBlack, 1);
  Text(img, xl, {ax.area.x + ax.area.width / 2 - TextWidth(xl) / 2, ax.area.y + ax.area.height + 40});
  // Vertical label: draw horizontally into a patch and rotate it.
  cv::Mat patch(24, TextWidth(yl) + 8, CV_8UC3, kWhite);
  Text(patch, yl, {4, 17});
  cv::Mat rotated;
  cv::rotate(patch, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
  const int px = 6, py = ax.area.y + ax.area.height / 2 - rotated.rows / 2;
  if (py >= 0 && py + rotated.rows <= img.rows) rotated.copyTo(img(cv::Rect(px, py, rotated.cols, rotated.rows)));
}

// The legend's size: a swatch, a gap and the longest name, one 20 px row per name.
cv::Size LegendSize(const std::vector<std::string>& names) {
  int text = 0;
  for (const std::string& n : names) text = std::max(text, TextWidth(n, 0.45));
  return {28 + text, static_cast<int>(names.size()) * 20};
}

void SetLayout(FigureLayout* layout, const cv::Mat& img, const cv::Rect& axes, cv::Point legend_at,
               const std::vector<std::string>& names) {
  if (!layout) return;
  const cv::Size legend = LegendSize(names);
  *layout = {img.cols,        img.rows,        axes.x,       axes.y, axes.width, axes.height, legend_at.x,
             legend_at.y - 10, legend.width, legend.height};
}

void DrawLegend(cv::Mat& img, const std::vector<std::string>& names, cv::Point at) {
  for (size_t i = 0; i < names.size(); ++i) {
    const int y = at.y + static_cast<int>(i) * 20;
    cv::rectangle(img, cv::Rect(at.x, y - 10, 22, 10), Color(i), cv::FILLED);
    Text(img, names[i], {at.x + 28, y}, 0.45);
  }
}

}  // namespace

std::string TickLabel(double v, double step) {
  int decimals = 0;
  while (decimals < 3) {
    const double scaled = step * std::pow(10.0, decimals);
    if (std::fabs(scaled - std::round(scaled)) < 1e-6 * std::max(1.0, scaled)) break;
    ++decimals;
  }
  if (std::fabs(v) < step * 1e-6) v = 0;  // no "-0"
  return fmt::format("{:.{}f}", v, decimals);
}

std::string AsciiFold(const std::string& text) {
  // OpenCV's Hershey fonts draw ASCII only: map the punctuation VLMs like, drop the rest.
  static const std::pair<const char*, const char*> kMap[] = {
      {"\xE2\x80\x98", "'"}, {"\xE2\x80\x99", "'"}, {"\xE2\x80\x9C", "\""}, {"\xE2\x80\x9D", "\""},
      {"\xE2\x80\x93", "-"}, {"\xE2\x80\x94", "-"}, {"\xE2\x80\xA6", "..."}, {"\xC2\xB0", " deg"}};
  std::string out;
  for (size_t i = 0; i < text.size();) {
    bool mapped = false;
    for (const auto& [from, to] : kMap) {
      const size_t n = std::char_traits<char>::length(from);
      if (text.compare(i, n, from) == 0) {
        out += to;
        i += n;
        mapped = true;
        break;
      }
    }
    if (mapped) continue;
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c < 0x80) {
      out += static_cast<char>(c == '\t' ? ' ' : c);
      ++i;
    } else {
      // Skip one UTF-8 sequence.
      int len = c >= 0xF0 ? 4 : c >= 0xE0 ? 3 : c >= 0xC0 ? 2 : 1;
      i += len;
      out += '?';
    }
  }
  return out;
}

std::vector<std::string> WrapText(const std::string& text, size_t max_chars) {
  std::vector<std::string> lines;
  size_t start = 0;
  while (start <= text.size()) {
    size_t nl = text.find('\n', start);
    if (nl == std::string::npos) nl = text.size();
    const std::string para = text.substr(start, nl - start);
    std::string line;
    size_t i = 0;
    while (i < para.size()) {
      while (i < para.size() && para[i] == ' ') ++i;
      size_t j = para.find(' ', i);
      if (j == std::string::npos) j = para.size();
      std::string word = para.substr(i, j - i);
      i = j;
      if (word.empty()) continue;
      while (word.size() > max_chars) {  // a word longer than a line is cut
        if (!line.empty()) lines.push_back(line), line.clear();
        lines.push_back(word.substr(0, max_chars));
        word = word.substr(max_chars);
      }
      if (line.empty()) {
        line = word;
      } else if (line.size() + 1 + word.size() <= max_chars) {
        line += " " + word;
      } else {
        lines.push_back(line);
        line = word;
      }
    }
    lines.push_back(line);
    start = nl + 1;
  }
  while (!lines.empty() && lines.back().empty()) lines.pop_back();
  return lines;
}

Status WriteLinePlot(const std::string& path, const std::string& title, const std::string& x_label,
                     const std::string& y_label, const std::vector<Series>& series, FigureLayout* layout) {
  std::vector<std::string> names;
  for (const Series& s : series) names.push_back(s.name);
  const cv::Point legend_at(585, 70);
  cv::Mat img(480, std::max(760, legend_at.x + LegendSize(names).width + 12), CV_8UC3, kWhite);
  double x0 = INFINITY, x1 = -INFINITY, y1 = 0;
  for (const Series& s : series) {
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.y[i])) continue;
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      y1 = std::max(y1, s.y[i]);
    }
  }
  if (!std::isfinite(x0)) x0 = 0, x1 = 1;
  if (x1 <= x0) x1 = x0 + 1;
  if (y1 <= 0) y1 = 1;
  Axes ax{cv::Rect(70, 50, 500, 370), 0.0, x1, 0.0, y1 * 1.08};
  DrawFrame(img, ax, title, x_label, y_label, true);
  for (size_t k = 0; k < series.size(); ++k) {
    const Series& s = series[k];
    cv::Point prev;
    bool have = false;
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.y[i])) {
        have = false;
        continue;
      }
      const cv::Point p = ax.P(s.x[i], s.y[i]);
      if (have) cv::line(img, prev, p, Color(k), 2, cv::LINE_AA);
      cv::circle(img, p, 3, Color(k), cv::FILLED, cv::LINE_AA);
      prev = p;
      have = true;
    }
  }
  DrawLegend(img, names, legend_at);
  SetLayout(layout, img, ax.area, legend_at, names);
  return WritePng(path, img);
}

Status WriteBarChart(const std::string& path, const std::string& title, const std::string& y_label,
                     const std::vector<std::string>& categories, const std::vector<std::string>& series_names,
                     const std::vector<std::vector<double>>& values, FigureLayout* layout) {
  const int width = std::max(760, 140 + static_cast<int>(categories.size()) * 110);
  const cv::Point legend_at(width - 10, 70);
  cv::Mat img(500, std::max(width + 180, legend_at.x + LegendSize(series_names).width + 12), CV_8UC3, kWhite);
  double y1 = 0;
  for (const auto& row : values) {
    for (double v : row) {
      if (std::isfinite(v)) y1 = std::max(y1, v);
    }
  }
  if (y1 <= 0) y1 = 1;
  Axes ax{cv::Rect(70, 50, width - 100, 360), 0.0, static_cast<double>(std::max<size_t>(1, categories.size())), 0.0,
          y1 * 1.1};
  DrawFrame(img, ax, title, "", y_label, false);
  const int ns = static_cast<int>(series_names.size());
  for (size_t c = 0; c < categories.size(); ++c) {
    const double group_w = 0.8 / std::max(1, ns);
    for (int s = 0; s < ns; ++s) {
      const double v = values[s][c];
      if (!std::isfinite(v)) continue;
      const double xa = c + 0.1 + s * group_w, xb = xa + group_w * 0.9;
      cv::rectangle(img, ax.P(xa, v), ax.P(xb, 0), Color(s), cv::FILLED);
    }
    const cv::Point p = ax.P(c + 0.5, 0);
    const std::string& label = categories[c];
    Text(img, label, {p.x - TextWidth(label, 0.4) / 2, p.y + 18}, 0.4);
  }
  DrawLegend(img, series_names, legend_at);
  SetLayout(layout, img, ax.area, legend_at, series_names);
  return WritePng(path, img);
}

namespace {

void DrawBox(cv::Mat& img, const Axes& ax, const BevBox& b, cv::Scalar color, int thickness) {
  const double c = std::cos(b.yaw), s = std::sin(b.yaw);
  const double hl = b.length / 2, hw = b.width / 2;
  const double lx[4] = {hl, hl, -hl, -hl}, ly[4] = {hw, -hw, -hw, hw};
  std::vector<cv::Point> pts;
  for (int i = 0; i < 4; ++i) {
    // BEV: ego x (forward) up the image, ego y (left) to the left.
    const double x = b.x + c * lx[i] - s * ly[i], y = b.y + s * lx[i] + c * ly[i];
    pts.push_back(ax.P(-y, x));
  }
  cv::polylines(img, pts, true, color, thickness, cv::LINE_AA);
  // Heading tick.
  cv::line(img, ax.P(-b.y, b.x), ax.P(-(b.y + s * hl), b.x + c * hl), color, thickness, cv::LINE_AA);
}

void DrawPath(cv::Mat& img, const Axes& ax, const std::vector<double>& xy, cv::Scalar color, int thickness, bool dots) {
  cv::Point prev = ax.P(0, 0);
  for (size_t i = 0; i + 1 < xy.size(); i += 2) {
    if (!std::isfinite(xy[i]) || !std::isfinite(xy[i + 1])) return;
    const cv::Point p = ax.P(-xy[i + 1], xy[i]);
    cv::line(img, prev, p, color, thickness, cv::LINE_AA);
    if (dots) cv::circle(img, p, thickness + 1, color, cv::FILLED, cv::LINE_AA);
    prev = p;
  }
}

}  // namespace

Status WriteBevPlot(const std::string& path, const BevScene& scene, FigureLayout* layout) {
  cv::Mat img(760, 560, CV_8UC3, kWhite);
  // Extent: everything drawn, at least 20 m ahead and +-10 m.
  double xmin = -8, xmax = 20, ymin = -10, ymax = 10;
  auto grow = [&](const std::vector<double>& xy) {
    for (size_t i = 0; i + 1 < xy.size(); i += 2) {
      if (!std::isfinite(xy[i]) || !std::isfinite(xy[i + 1])) continue;
      xmin = std::min(xmin, xy[i] - 3);
      xmax = std::max(xmax, xy[i] + 3);
      ymin = std::min(ymin, xy[i + 1] - 3);
      ymax = std::max(ymax, xy[i + 1] + 3);
    }
  };
  grow(scene.gt_xy);
  for (const auto& c : scene.candidates) grow(c);
  // Equal scale on both axes: widen the narrower range.
  const cv::Rect area(60, 80, 460, 600);
  const double sx = (ymax - ymin) / area.width, sy = (xmax - xmin) / area.height;
  if (sx > sy) {
    const double extra = (sx * area.height - (xmax - xmin)) / 2;
    xmin -= extra, xmax += extra;
  } else {
    const double extra = (sy * area.width - (ymax - ymin)) / 2;
    ymin -= extra, ymax += extra;
  }
  Axes ax{area, -ymax, -ymin, xmin, xmax};
  DrawFrame(img, ax, scene.title, "-y (m, right)", "x (m, forward)", true);
  for (size_t i = 0; i < scene.notes.size() && i < 3; ++i) {
    Text(img, scene.notes[i], {60, 18 + static_cast<int>(i) * 15}, 0.4);
  }
  // Drawn on a copy whose axes area alone is kept: a far agent is cut at the frame.
  cv::Mat layer = img.clone();
  for (const BevBox& a : scene.agents) {
    if (a.frame == 0) {
      DrawBox(layer, ax, a, cv::Scalar(60, 60, 60), 2);
    } else {
      const int shade = 150 + std::min(90, a.frame * 7);
      DrawBox(layer, ax, a, cv::Scalar(shade, shade, 255), 1);
    }
  }
  for (size_t k = 0; k < scene.candidates.size(); ++k) {
    if (static_cast<int>(k) == scene.selected) continue;
    DrawPath(layer, ax, scene.candidates[k], cv::Scalar(230, 170, 120), 1, false);
  }
  if (scene.selected >= 0 && scene.selected < static_cast<int>(scene.candidates.size())) {
    DrawPath(layer, ax, scene.candidates[scene.selected], cv::Scalar(200, 80, 20), 2, true);
  }
  DrawPath(layer, ax, scene.gt_xy, cv::Scalar(40, 160, 40), 2, true);
  DrawBox(layer, ax, BevBox{0, 0, 4.084, 1.85, 0, 0}, cv::Scalar(0, 0, 0), 2);
  layer(area).copyTo(img(area));
  cv::rectangle(img, area, kBlack, 1);
  const int ly = 745;
  cv::line(img, {60, ly - 4}, {85, ly - 4}, cv::Scalar(40, 160, 40), 2);
  Text(img, "ground truth", {90, ly}, 0.4);
  cv::line(img, {190, ly - 4}, {215, ly - 4}, cv::Scalar(200, 80, 20), 2);
  Text(img, "selected", {220, ly}, 0.4);
  cv::line(img, {290, ly - 4}, {315, ly - 4}, cv::Scalar(230, 170, 120), 1);
  Text(img, "other candidates", {320, ly}, 0.4);
  cv::rectangle(img, cv::Rect(445, ly - 9, 10, 10), cv::Scalar(60, 60, 60), 1);
  Text(img, "agents", {460, ly}, 0.4);
  if (layout) *layout = {img.cols, img.rows, area.x, area.y, area.width, area.height, 60, ly - 10,
                         460 + TextWidth("agents", 0.4) - 60, 14};
  return WritePng(path, img);
}

bool ProjectEgoPoint(const double* K, const double* e, double x, double y, double z, double* u, double* v) {
  for (int i = 0; i < 9; ++i) {
    if (!std::isfinite(K[i])) return false;
  }
  for (int i = 0; i < 7; ++i) {
    if (!std::isfinite(e[i])) return false;
  }
  const double qw = e[3], qx = e[4], qy = e[5], qz = e[6];
  const double n = std::sqrt(qw * qw + qx * qx + qy * qy + qz * qz);
  if (n < 1e-12) return false;
  const double w = qw / n, a = qx / n, b = qy / n, c = qz / n;
  // R maps sensor to ego; a point in the ego frame goes to the sensor frame with R^T (p - t).
  const double R[9] = {1 - 2 * (b * b + c * c), 2 * (a * b - c * w),     2 * (a * c + b * w),
                       2 * (a * b + c * w),     1 - 2 * (a * a + c * c), 2 * (b * c - a * w),
                       2 * (a * c - b * w),     2 * (b * c + a * w),     1 - 2 * (a * a + b * b)};
  const double d[3] = {x - e[0], y - e[1], z - e[2]};
  const double pc[3] = {R[0] * d[0] + R[3] * d[1] + R[6] * d[2], R[1] * d[0] + R[4] * d[1] + R[7] * d[2],
                        R[2] * d[0] + R[5] * d[1] + R[8] * d[2]};
  if (pc[2] < 0.5) return false;
  const double px = K[0] * pc[0] + K[1] * pc[1] + K[2] * pc[2];
  const double py = K[3] * pc[0] + K[4] * pc[1] + K[5] * pc[2];
  const double pz = K[6] * pc[0] + K[7] * pc[1] + K[8] * pc[2];
  *u = px / pz;
  *v = py / pz;
  return true;
}

Status WriteCameraOverlay(const std::string& path, const CameraOverlay& o) {
  cv::Mat image = cv::imread(o.image_path, cv::IMREAD_COLOR);
  if (image.empty()) return Status::NotFound("camera image {} cannot be read", o.image_path);
  auto draw = [&](const std::vector<double>& xy, cv::Scalar color) {
    cv::Point prev;
    bool have = false;
    // The ego origin (rear axle, on the ground) first, then the waypoints on the ground plane.
    for (int i = -1; i < static_cast<int>(xy.size() / 2); ++i) {
      const double x = i < 0 ? 0.0 : xy[2 * i], y = i < 0 ? 0.0 : xy[2 * i + 1];
      double u, v;
      if (!ProjectEgoPoint(o.intrinsic, o.extrinsic, x, y, 0.0, &u, &v)) {
        have = false;
        continue;
      }
      const cv::Point p(static_cast<int>(std::lround(u)), static_cast<int>(std::lround(v)));
      if (have) cv::line(image, prev, p, color, 4, cv::LINE_AA);
      if (i >= 0) cv::circle(image, p, 6, color, cv::FILLED, cv::LINE_AA);
      prev = p;
      have = true;
    }
  };
  draw(o.gt_xy, cv::Scalar(40, 200, 40));
  draw(o.pred_xy, cv::Scalar(20, 80, 230));
  // Scale the image to 900 px wide, and put the text panel beside it.
  const double scale = 900.0 / image.cols;
  cv::Mat small;
  cv::resize(image, small, cv::Size(900, static_cast<int>(std::lround(image.rows * scale))), 0, 0, cv::INTER_AREA);
  const std::vector<std::string> lines = WrapText(o.text.empty() ? "(no reasoning text)" : AsciiFold(o.text), 58);
  const int panel_w = 480;
  const int height = std::max(small.rows + 40, 60 + static_cast<int>(lines.size()) * 18);
  cv::Mat canvas(height, small.cols + panel_w, CV_8UC3, kWhite);
  small.copyTo(canvas(cv::Rect(0, 40, small.cols, small.rows)));
  Text(canvas, o.title, {8, 26}, 0.55);
  cv::line(canvas, {small.cols - 330, 20}, {small.cols - 300, 20}, cv::Scalar(40, 200, 40), 3);
  Text(canvas, "ground truth", {small.cols - 295, 25}, 0.45);
  cv::line(canvas, {small.cols - 180, 20}, {small.cols - 150, 20}, cv::Scalar(20, 80, 230), 3);
  Text(canvas, "prediction", {small.cols - 145, 25}, 0.45);
  for (size_t i = 0; i < lines.size(); ++i) {
    Text(canvas, lines[i], {small.cols + 12, 60 + static_cast<int>(i) * 18}, 0.42);
  }
  return WritePng(path, canvas);
}

}  // namespace navidrive::viz
