// PNG figures of an evaluation report, drawn with OpenCV (no plotting library): line plots,
// grouped bar charts, bird's-eye views of a clip, and camera overlays of projected waypoints.
// Every writer encodes in memory and replaces the file atomically.
#pragma once

#include <string>
#include <vector>

#include "util/status.h"

namespace navidrive::viz {

// Where a figure put its parts, in pixels, for tests that check nothing is cut or spills over.
struct FigureLayout {
  int width = 0, height = 0;
  int axes_x = 0, axes_y = 0, axes_width = 0, axes_height = 0;      // the plotting area
  int legend_x = 0, legend_y = 0, legend_width = 0, legend_height = 0;  // its text included
};

struct Series {
  std::string name;
  std::vector<double> x, y;
};

// The image widens until the legend's longest name fits; tick labels carry the decimals their
// step needs (2.5, not 2).
Status WriteLinePlot(const std::string& path, const std::string& title, const std::string& x_label,
                     const std::string& y_label, const std::vector<Series>& series, FigureLayout* layout = nullptr);

// values[s][c]: series s, category c; a non-finite value draws no bar (group absent).
Status WriteBarChart(const std::string& path, const std::string& title, const std::string& y_label,
                     const std::vector<std::string>& categories, const std::vector<std::string>& series_names,
                     const std::vector<std::vector<double>>& values, FigureLayout* layout = nullptr);

struct BevBox {
  double x = 0, y = 0, length = 0, width = 0, yaw = 0;  // centre, size along / across yaw, ego frame
  int frame = 0;                                        // 0 current, 1..12 future
};

struct BevScene {
  std::string title;
  std::vector<double> gt_xy;                    // 24
  std::vector<std::vector<double>> candidates;  // K x 24
  int selected = -1;                            // drawn bold
  std::vector<BevBox> agents;
  std::vector<std::string> notes;  // lines printed under the title
};

// Agents, candidates and the truth are clipped to the axes: nothing is drawn over the title.
Status WriteBevPlot(const std::string& path, const BevScene& scene, FigureLayout* layout = nullptr);

// Pinhole projection of a point in the ego frame through a camera with intrinsic K (row-major)
// and sensor -> ego extrinsic (tx, ty, tz, qw, qx, qy, qz). False behind the camera (z < 0.5 m).
bool ProjectEgoPoint(const double* intrinsic, const double* extrinsic, double x, double y, double z, double* u,
                     double* v);

struct CameraOverlay {
  std::string image_path;
  const double* intrinsic = nullptr;  // 9
  const double* extrinsic = nullptr;  // 7
  std::vector<double> gt_xy;          // 24
  std::vector<double> pred_xy;        // 24 (the selected candidate)
  std::string title;
  std::string text;  // the reasoning, wrapped into a panel beside the image
};

// NotFound when the image cannot be read.
Status WriteCameraOverlay(const std::string& path, const CameraOverlay& overlay);

// An axis tick's label: as many decimals as the step needs to be exact (2.5 -> "2.5", 10 -> "10",
// 0.25 -> "0.25"), at most 3, and no "-0".
std::string TickLabel(double value, double step);

// UTF-8 -> ASCII for OpenCV's fonts: curly quotes and dashes mapped, other characters become '?'.
std::string AsciiFold(const std::string& text);
// Greedy word wrap to at most `max_chars` per line, keeping explicit newlines.
std::vector<std::string> WrapText(const std::string& text, size_t max_chars);

}  // namespace navidrive::viz
