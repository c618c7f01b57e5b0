// Figures, projection, glTF export, and the report's index.html screenshotted in headless chromium.
#include <cmath>
#include <filesystem>

#include <assimp/Importer.hpp>
#include <assimp/scene.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "../eval/test_clips.h"
#include "eval/report.h"
#include "viz/gltf.h"
#include "viz/plot.h"

namespace navidrive::viz {
namespace {

namespace fs = std::filesystem;

// nuScenes CAM_FRONT-like: camera z (optical axis) = ego x, camera x = -ego y, camera y = -ego z:
// R = [[0, 0, 1], [-1, 0, 0], [0, -1, 0]] -> quaternion (w, x, y, z) = (0.5, -0.5, 0.5, -0.5).
const double kK[9] = {1000, 0, 800, 0, 1000, 450, 0, 0, 1};
const double kE[7] = {1.5, 0.0, 1.5, 0.5, -0.5, 0.5, -0.5};

TEST(Projection, PinholeWithSensorToEgoExtrinsic) {
  double u, v;
  // 10 m ahead of the camera at its height: the principal point.
  ASSERT_TRUE(ProjectEgoPoint(kK, kE, 11.5, 0.0, 1.5, &u, &v));
  EXPECT_NEAR(u, 800, 1e-9);
  EXPECT_NEAR(v, 450, 1e-9);
  // 1 m to the left: 100 px left of centre. On the ground (1.5 m below): 150 px down.
  ASSERT_TRUE(ProjectEgoPoint(kK, kE, 11.5, 1.0, 0.0, &u, &v));
  EXPECT_NEAR(u, 700, 1e-9);
  EXPECT_NEAR(v, 600, 1e-9);
  // Behind the camera: not projected.
  EXPECT_FALSE(ProjectEgoPoint(kK, kE, 0.0, 0.0, 0.0, &u, &v));
  const double nan_k[9] = {NAN, 0, 0, 0, 0, 0, 0, 0, 1};
  EXPECT_FALSE(ProjectEgoPoint(nan_k, kE, 11.5, 0, 0, &u, &v));
}

TEST(Text, WrapAndFold) {
  const auto lines = WrapText("Perception: a b c\n\nAction: slow down", 12);
  ASSERT_EQ(lines.size(), 5u);
  EXPECT_EQ(lines[0], "Perception:");
  EXPECT_EQ(lines[1], "a b c");
  EXPECT_EQ(lines[2], "");
  EXPECT_EQ(lines[3], "Action: slow");
  EXPECT_EQ(lines[4], "down");
  EXPECT_EQ(AsciiFold("vehicle\xE2\x80\x99s \xE2\x80\x9Cgo\xE2\x80\x9D"), "vehicle's \"go\"");
}

std::vector<double> Line(double dy) {
  std::vector<double> v(24);
  for (int i = 0; i < 12; ++i) v[2 * i] = 2.0 * (i + 1), v[2 * i + 1] = dy * (i + 1);
  return v;
}

TEST(Plots, PngsAreWrittenAndNotBlank) {
  const std::string dir = eval::testing::TempDir("viz_plots");
  Series s{"cv", {0.5, 1, 1.5}, {0.1, 0.3, 0.6}};
  ASSERT_TRUE(WriteLinePlot(dir + "/line.png", "L2", "t (s)", "L2 (m)", {s}).ok());
  ASSERT_TRUE(WriteBarChart(dir + "/bar.png", "per command", "L2 (m)", {"Keep_Straight", "Hard_Left"}, {"a", "b"},
                            {{0.5, NAN}, {0.7, 1.2}})
                  .ok());
  BevScene scene;
  scene.title = "clip";
  scene.gt_xy = Line(0);
  scene.candidates = {Line(0.1), Line(-0.2)};
  scene.selected = 0;
  scene.agents = {{10, 3, 4.5, 1.8, 0.3, 0}, {12, 3, 4.5, 1.8, 0.3, 4}};
  ASSERT_TRUE(WriteBevPlot(dir + "/bev.png", scene).ok());
  for (const char* f : {"line.png", "bar.png", "bev.png"}) {
    cv::Mat img = cv::imread(dir + "/" + f);
    ASSERT_FALSE(img.empty()) << f;
    cv::Scalar mean, sd;
    cv::meanStdDev(img, mean, sd);
    EXPECT_GT(sd[0], 5.0) << f << " looks blank";
  }
}

TEST(Plots, TickLabelsCarryTheirStepsDecimals) {
  EXPECT_EQ(TickLabel(2.5, 2.5), "2.5");
  EXPECT_EQ(TickLabel(12.5, 2.5), "12.5");
  EXPECT_EQ(TickLabel(10, 2.5), "10.0");
  EXPECT_EQ(TickLabel(10, 2), "10");
  EXPECT_EQ(TickLabel(0.75, 0.25), "0.75");
  EXPECT_EQ(TickLabel(-1e-12, 1), "0");
}

// Long legend names fit inside the image (its last column stays white), and a BEV agent far
// outside the axes is cut at the frame: above the axes the image is white.
TEST(Plots, LegendsFitAndTheBevKeepsToItsAxes) {
  const std::string dir = eval::testing::TempDir("viz_layout");
  const std::vector<std::string> names = {"driver-tiny (min_ade_of_6)", "driver-tiny.single (single)",
                                          "a model with a long ablation name (min_ade_of_6)"};
  std::vector<Series> series;
  for (const std::string& n : names) series.push_back({n, {1, 2, 3}, {0.5, 2.5, 12.36}});
  FigureLayout line, bar, bev;
  ASSERT_TRUE(WriteLinePlot(dir + "/line.png", "L2", "t (s)", "L2 (m)", series, &line).ok());
  ASSERT_TRUE(WriteBarChart(dir + "/bar.png", "per command", "L2 (m)", {"Keep_Straight"}, names, {{1}, {2}, {3}}, &bar)
                  .ok());
  for (const auto& [file, l] : {std::pair{"line.png", line}, std::pair{"bar.png", bar}}) {
    EXPECT_LE(l.legend_x + l.legend_width, l.width) << file;
    cv::Mat img = cv::imread(dir + "/" + file);
    ASSERT_EQ(img.cols, l.width) << file;
    EXPECT_EQ(cv::countNonZero(cv::Scalar::all(255) - img.col(img.cols - 1).reshape(1)), 0) << file << ": text at the edge";
  }
  BevScene scene;
  scene.gt_xy = Line(0);
  scene.candidates = {Line(0.1)};
  scene.selected = 0;
  scene.agents = {{200, 0, 60, 40, 0.3, 0}, {-150, 80, 30, 30, 0, 2}};
  ASSERT_TRUE(WriteBevPlot(dir + "/bev.png", scene, &bev).ok());
  cv::Mat img = cv::imread(dir + "/bev.png");
  ASSERT_EQ(img.rows, bev.height);
  const cv::Mat above = img(cv::Rect(0, 0, img.cols, bev.axes_y - 3)).clone().reshape(1);
  EXPECT_EQ(cv::countNonZero(cv::Scalar::all(255) - above), 0) << "something is drawn above the axes";
}

TEST(Plots, CameraOverlayDrawsProjectedWaypoints) {
  const std::string dir = eval::testing::TempDir("viz_camera");
  cv::Mat grey(900, 1600, CV_8UC3, cv::Scalar(128, 128, 128));
  ASSERT_TRUE(cv::imwrite(dir + "/front.png", grey));
  CameraOverlay o;
  o.image_path = dir + "/front.png";
  o.intrinsic = kK;
  o.extrinsic = kE;
  o.gt_xy = Line(0);
  o.pred_xy = Line(0.2);
  o.title = "CAM_FRONT";
  o.text = "Perception: a car ahead.\nAction: keep the lane.";
  ASSERT_TRUE(WriteCameraOverlay(dir + "/overlay.png", o).ok());
  cv::Mat out = cv::imread(dir + "/overlay.png");
  ASSERT_FALSE(out.empty());
  EXPECT_EQ(out.cols, 900 + 480);
  // The ground truth at 20 m ahead on the ground projects to u = 800, v = 450 + 1000 * 1.5 / 18.5
  // = 531 in the original image, scaled by 900 / 1600 and shifted 40 px down: green there.
  const cv::Vec3b px = out.at<cv::Vec3b>(static_cast<int>(std::lround(531.08 * 0.5625)) + 40,
                                         static_cast<int>(std::lround(800 * 0.5625)));
  EXPECT_GT(px[1], 150);
  EXPECT_LT(px[2], 120);
  o.image_path = dir + "/missing.jpg";
  EXPECT_EQ(WriteCameraOverlay(dir + "/x.png", o).code(), StatusCode::kNotFound);
}

TEST(Gltf, GlbRoundTripsThroughAssimp) {
  const std::string dir = eval::testing::TempDir("viz_glb");
  GlbClip c;
  c.name = "tok";
  c.gt_xy = Line(0);
  c.candidates = {Line(0.1), Line(-0.1), Line(0.3)};
  c.selected = 1;
  c.agents = {{10, 3, 0.8, 4.5, 1.8, 1.6, 0.2, 0}, {11, 3, 0.8, 4.5, 1.8, 1.6, 0.2, 3}};
  c.future_agents = true;
  ASSERT_TRUE(ExportClipGlb(dir + "/clip.glb", c).ok());
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(dir + "/clip.glb", 0);
  ASSERT_NE(scene, nullptr) << importer.GetErrorString();
  // ego box, ground truth, 3 candidates, current agents, future agents.
  EXPECT_EQ(scene->mNumMeshes, 7u);
  unsigned triangles = 0;
  for (unsigned i = 0; i < scene->mNumMeshes; ++i) triangles += scene->mMeshes[i]->mNumFaces;
  EXPECT_EQ(scene->mMeshes[0]->mNumFaces, 12u);  // a box
  // Boxes: 12 triangles each (ego, 1 current agent, 1 future agent); ribbons: 12 segments x 2
  // faces x 2 triangles for the ground truth and each of the 3 candidates.
  EXPECT_EQ(triangles, 3u * 12 + 4u * 12 * 4);
}

TEST(Report, IndexHtmlScreenshotInHeadlessChromium) {
  if (!fs::exists("/usr/bin/chromium")) GTEST_SKIP() << "/usr/bin/chromium is not installed";
  const std::string dir = eval::testing::TempDir("viz_report");
  // A small dataset with cameras: 3 clips, one CAM_FRONT image (synthetic, in the "dataroot").
  fs::create_directories(dir + "/dataroot/samples/CAM_FRONT");
  cv::Mat road(900, 1600, CV_8UC3, cv::Scalar(90, 110, 120));
  ASSERT_TRUE(cv::imwrite(dir + "/dataroot/samples/CAM_FRONT/a.jpg", road));
  std::vector<eval::testing::TestClip> clips;
  for (int i = 0; i < 3; ++i) {
    eval::testing::TestClip c;
    c.token = "tok" + std::to_string(i);
    c.gt = eval::testing::Straight(3.0 + i);
    c.speed = 3.0;
    c.cam_front = "samples/CAM_FRONT/a.jpg";
    c.agents = {{0, 8, 3.5}, {4, 9, 3.5}};
    clips.push_back(c);
  }
  ASSERT_TRUE(eval::testing::WriteTestClips(dir + "/clips.arrow", clips, true, true).ok());
  std::vector<eval::testing::TestPrediction> preds;
  for (int i = 0; i < 3; ++i) preds.push_back({"tok" + std::to_string(i), {Line(0.05 * i), Line(-0.1), Line(0.2)}});
  ASSERT_TRUE(eval::testing::WriteTestPredictions(dir + "/pred.arrow", preds).ok());
  eval::EvalOptions o;
  o.clips_path = dir + "/clips.arrow";
  o.predictions_paths = {dir + "/pred.arrow"};
  o.dataroot = dir + "/dataroot";
  o.out_dir = dir + "/report";
  o.bootstrap_resamples = 100;
  o.num_samples = 2;
  ASSERT_TRUE(eval::RunEval(o).ok());
  for (const char* f : {"index.html", "l2_vs_horizon.png", "metrics.json"}) EXPECT_TRUE(fs::exists(o.out_dir + "/" + f)) << f;
  int bev = 0, cam = 0, glb = 0;
  for (const auto& e : fs::directory_iterator(o.out_dir)) {
    const std::string n = e.path().filename().string();
    bev += n.rfind("bev_", 0) == 0;
    cam += n.rfind("cam_", 0) == 0;
    glb += e.path().extension() == ".glb";
  }
  EXPECT_EQ(bev, 2);
  EXPECT_EQ(cam, 2);
  EXPECT_EQ(glb, 1);

  const std::string png = dir + "/screenshot.png";
  const std::string cmd = std::string(NAVIDRIVE_SOURCE_DIR) + "/scripts/check-report.sh " + o.out_dir +
                          "/index.html " + png + " 1280,2400";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  cv::Mat shot = cv::imread(png);
  ASSERT_FALSE(shot.empty());
  EXPECT_EQ(shot.cols, 1280);
  cv::Scalar mean, sd;
  cv::meanStdDev(shot, mean, sd);
  EXPECT_GT(sd[0], 10.0) << "the screenshot looks blank";
}

}  // namespace
}  // namespace navidrive::viz
