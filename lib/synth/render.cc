#include "synth/render.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace navidrive::synth {
namespace {

using Vec3 = std::array<double, 3>;
constexpr double kNear = 0.3;

struct View {
  const EgoState& ego;
  const Camera& cam;
  // World point -> camera frame.
  Vec3 ToCamera(double wx, double wy, double wz) const {
    const double dx = wx - ego.x, dy = wy - ego.y;
    const double c = std::cos(ego.yaw), s = std::sin(ego.yaw);
    const Vec3 e{c * dx + s * dy - cam.position[0], -s * dx + c * dy - cam.position[1], wz - cam.position[2]};
    Vec3 out{};
    for (int k = 0; k < 3; ++k) {
      out[k] = cam.ego_from_camera[0][k] * e[0] + cam.ego_from_camera[1][k] * e[1] + cam.ego_from_camera[2][k] * e[2];
    }
    return out;
  }
  cv::Point Project(const Vec3& c) const {
    // Points just past the near plane land far outside the image; keep them in int range.
    const double u = std::clamp(cam.fx * c[0] / c[2] + cam.cx, -1e5, 1e5);
    const double v = std::clamp(cam.fy * c[1] / c[2] + cam.cy, -1e5, 1e5);
    return {static_cast<int>(std::lround(u)), static_cast<int>(std::lround(v))};
  }
};

// Clips a polygon (camera frame) to z >= kNear, then projects it.
std::vector<cv::Point> ClipProject(const View& view, const std::vector<Vec3>& poly) {
  std::vector<Vec3> clipped;
  for (size_t i = 0; i < poly.size(); ++i) {
    const Vec3& a = poly[i];
    const Vec3& b = poly[(i + 1) % poly.size()];
    const bool ain = a[2] >= kNear, bin = b[2] >= kNear;
    if (ain) clipped.push_back(a);
    if (ain != bin) {
      const double u = (kNear - a[2]) / (b[2] - a[2]);
      clipped.push_back({a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1]), kNear});
    }
  }
  std::vector<cv::Point> out;
  for (const Vec3& c : clipped) out.push_back(view.Project(c));
  return out;
}

double Depth(const std::vector<Vec3>& poly) {
  double d = 0;
  for (const Vec3& c : poly) d += c[2];
  return d / static_cast<double>(poly.size());
}

struct Poly {
  std::vector<Vec3> pts;  // camera frame
  cv::Scalar color;
};

bool FarFirst(const Poly& a, const Poly& b) { return Depth(a.pts) > Depth(b.pts); }

void FillPolys(const View& view, const std::vector<Poly>& polys, cv::Mat& img) {
  for (const Poly& p : polys) {
    const auto pts = ClipProject(view, p.pts);
    if (pts.size() >= 3) cv::fillConvexPoly(img, pts, p.color, cv::LINE_AA);
  }
}

// Sky above the horizon, ground below (the cameras look level).
void PaintSkyAndGround(const Camera& camera, cv::Mat& img) {
  const int height = img.rows;
  const int horizon = std::clamp(static_cast<int>(camera.cy), 0, height);
  for (int y = 0; y < height; ++y) {
    const double u = static_cast<double>(y) / height;
    const cv::Vec3b color = y < horizon ? cv::Vec3b(static_cast<uchar>(235 - 60 * u), static_cast<uchar>(200 - 40 * u), 150)
                                        : cv::Vec3b(90, static_cast<uchar>(120 + 20 * u), 95);
    img.row(y).setTo(cv::Scalar(color[0], color[1], color[2]));
  }
}

struct RoadPoint {
  double x, y, yaw;
};

// The road's centre: the ego path every 2 m, extended straight past both ends (60 m back, 80 m
// ahead) so that the road does not end in view at a scene's first and last keyframes.
std::vector<RoadPoint> RoadCentre(const Scenario& scenario) {
  std::vector<RoadPoint> path;
  const EgoState& first = scenario.ego.front();
  const EgoState& last = scenario.ego.back();
  for (double d = -60; d < 0; d += 2) path.push_back({first.x + d * std::cos(first.yaw), first.y + d * std::sin(first.yaw), first.yaw});
  double acc = 0;
  for (size_t i = 0; i < scenario.ego.size(); ++i) {
    if (i > 0) acc += std::hypot(scenario.ego[i].x - scenario.ego[i - 1].x, scenario.ego[i].y - scenario.ego[i - 1].y);
    if (i == 0 || acc >= 2.0) {
      path.push_back({scenario.ego[i].x, scenario.ego[i].y, scenario.ego[i].yaw});
      acc = 0;
    }
  }
  for (double d = 2; d <= 80; d += 2) path.push_back({last.x + d * std::cos(last.yaw), last.y + d * std::sin(last.yaw), last.yaw});
  return path;
}

// The road along the ego path: ego lane right of the centre line, oncoming lane left of it.
void DrawRoad(const View& view, const std::vector<RoadPoint>& path, cv::Mat& img) {
  std::vector<Poly> road, marks;
  auto at = [](const RoadPoint& p, double lateral) {
    return std::array<double, 2>{p.x - lateral * std::sin(p.yaw), p.y + lateral * std::cos(p.yaw)};
  };
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    const double dist = std::hypot(path[i].x - view.ego.x, path[i].y - view.ego.y);
    if (dist > 90) continue;
    const auto l0 = at(path[i], 5.4), r0 = at(path[i], -1.9), l1 = at(path[i + 1], 5.4), r1 = at(path[i + 1], -1.9);
    road.push_back({{view.ToCamera(l0[0], l0[1], 0), view.ToCamera(l1[0], l1[1], 0), view.ToCamera(r1[0], r1[1], 0),
                     view.ToCamera(r0[0], r0[1], 0)},
                    cv::Scalar(70, 70, 70)});
    if (i % 3 == 0) {  // dashed centre line
      const auto a0 = at(path[i], 1.68), b0 = at(path[i], 1.82), a1 = at(path[i + 1], 1.68), b1 = at(path[i + 1], 1.82);
      marks.push_back({{view.ToCamera(a0[0], a0[1], 0.01), view.ToCamera(a1[0], a1[1], 0.01),
                        view.ToCamera(b1[0], b1[1], 0.01), view.ToCamera(b0[0], b0[1], 0.01)},
                       cv::Scalar(230, 230, 230)});
    }
  }
  std::sort(road.begin(), road.end(), FarFirst);
  FillPolys(view, road, img);
  FillPolys(view, marks, img);
}

// Agents: the visible faces of each box, far boxes first.
void DrawBoxes(const View& view, const std::vector<Box>& boxes, cv::Mat& img) {
  static const cv::Scalar kColors[] = {cv::Scalar(60, 60, 200), cv::Scalar(40, 160, 230), cv::Scalar(200, 120, 40),
                                       cv::Scalar(0, 140, 255)};
  std::vector<Poly> faces;
  for (const Box& b : boxes) {
    const double c = std::cos(b.yaw), s = std::sin(b.yaw);
    Vec3 corners[8];
    for (int k = 0; k < 8; ++k) {
      const double lx = (k & 1 ? 0.5 : -0.5) * b.length, ly = (k & 2 ? 0.5 : -0.5) * b.width, z = k & 4 ? b.height : 0.0;
      corners[k] = view.ToCamera(b.x + c * lx - s * ly, b.y + s * lx + c * ly, z);
    }
    static const int kFaces[6][4] = {{0, 1, 3, 2}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 3, 7, 5}};
    for (int f = 0; f < 6; ++f) {
      std::vector<Vec3> pts;
      for (int k = 0; k < 4; ++k) pts.push_back(corners[kFaces[f][k]]);
      const double shade = f == 1 ? 1.0 : 0.6 + 0.08 * f;
      const cv::Scalar base = kColors[std::clamp(b.category_class, 0, 3)];
      faces.push_back({pts, cv::Scalar(base[0] * shade, base[1] * shade, base[2] * shade)});
    }
  }
  std::sort(faces.begin(), faces.end(), FarFirst);
  FillPolys(view, faces, img);
}

}  // namespace

cv::Mat RenderCamera(const Scenario& scenario, const EgoState& ego, const Camera& camera, const std::vector<Box>& boxes,
                     int width, int height) {
  cv::Mat img(height, width, CV_8UC3);
  const View view{ego, camera};
  PaintSkyAndGround(camera, img);
  DrawRoad(view, RoadCentre(scenario), img);
  DrawBoxes(view, boxes, img);
  return img;
}

}  // namespace navidrive::synth
