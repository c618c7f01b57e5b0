// Hand-made clips for the navi tests, written as clips shards (the declared columns plus
// image_paths and agents) by the shared builder of tests/common, and their camera JPEGs.
#pragma once

#include <gtest/gtest.h>

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/clips_shard.h"
#include "navi/clip_input.h"
#include "shard/reader.h"

namespace navidrive::navi::testing {

inline std::string TempDir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("navi_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

// One utf8 column of a shard (nullopt for nulls), failing the test on an unreadable shard.
inline std::vector<std::optional<std::string>> ReadColumn(const std::string& path, const std::string& name) {
  auto reader = shard::ShardReader::Open(path);
  EXPECT_TRUE(reader.ok()) << reader.status().ToString();
  if (!reader.ok()) return {};
  auto column = shard::ReadStringColumn(**reader, name);
  EXPECT_TRUE(column.ok()) << column.status().ToString();
  return column.ok() ? *column : std::vector<std::optional<std::string>>{};
}

// A straight drive at `speed` m/s: past keyframes behind the ego on the x axis; the future runs
// on for 6 s (x = 6 * speed, y = end_y at the end, so the endpoint rule gives the command).
inline ClipInput StraightClip(const std::string& token, double speed, double end_y = 0.0) {
  ClipInput c;
  c.token = token;
  c.scene_name = "scene-test";
  for (int i = 0; i < 4; ++i) c.wp_past[3 * i] = -speed * 0.5 * (4 - i);
  for (int i = 0; i < 12; ++i) {
    const double f = (i + 1) / 12.0;
    c.wp_future[3 * i] = speed * 0.5 * (i + 1);
    c.wp_future[3 * i + 1] = end_y * f * f;
  }
  c.speed_mps = speed;
  c.has_agents = true;
  for (int k = 0; k < kNumCameras; ++k) {
    c.image_paths[k] = "samples/" + std::string(kClipCameraOrder[k]) + "/" + token + ".jpg";
  }
  return c;
}

inline Agent MakeAgent(int frame, const std::string& id, const std::string& category, double x, double y) {
  Agent a;
  a.frame = frame;
  a.instance_token = id;
  a.category = category;
  a.x = x, a.y = y;
  a.width = 1.9, a.length = 4.5, a.height = 1.6;
  a.visibility = 4;
  return a;
}

// The clips shard of `clips`, through the shared builder (tests/common/clips_shard.h).
inline void WriteClips(const std::string& path, const std::vector<ClipInput>& clips) {
  std::vector<test_common::ClipsShardRow> rows;
  for (const ClipInput& c : clips) {
    test_common::ClipsShardRow r;
    r.token = c.token;
    r.scene_name = c.scene_name;
    r.wp_past = c.wp_past;
    r.wp_future = c.wp_future;
    r.speed_mps = c.speed_mps;
    r.accel_mps2 = c.accel_mps2;
    r.yaw_rate_rps = c.yaw_rate_rps;
    r.image_paths = c.image_paths;
    for (const Agent& a : c.agents) {
      r.agents.push_back({a.frame, a.instance_token, a.category, a.x, a.y, a.z, a.width, a.length, a.height, a.yaw,
                          a.visibility});
    }
    rows.push_back(std::move(r));
  }
  test_common::ClipsShardColumns columns;
  columns.image_paths = true;
  columns.producer = "navi-test";
  const Status st = test_common::WriteClipsShard(path, rows, columns);
  ASSERT_TRUE(st.ok()) << st.ToString();
}

// 6 JPEGs per clip under dataroot (each camera a different flat colour, 1600 x 900 like nuScenes).
inline void WriteImages(const std::string& dataroot, const std::vector<ClipInput>& clips, int width = 1600,
                        int height = 900) {
  for (const ClipInput& c : clips) {
    for (int k = 0; k < kNumCameras; ++k) {
      if (c.image_paths[k].empty()) continue;
      const std::filesystem::path p = std::filesystem::path(dataroot) / c.image_paths[k];
      std::filesystem::create_directories(p.parent_path());
      cv::Mat img(height, width, CV_8UC3, cv::Scalar(40 * k, 255 - 40 * k, 128));
      cv::putText(img, c.token, cv::Point(20, height / 2), cv::FONT_HERSHEY_SIMPLEX, 2.0, cv::Scalar(255, 255, 255), 3);
      ASSERT_TRUE(cv::imwrite(p.string(), img));
    }
  }
}

}  // namespace navidrive::navi::testing
