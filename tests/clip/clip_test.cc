#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "common/json_files.h"

#include "release/navidrive_jsonl.h"
#include "release/slice.h"
#include "clip/slicer.h"
#include "command/labeler.h"
#include "shard/declared.h"
#include "shard/metadata.h"
#include "shard/reader.h"
#include "synth/synth.h"

namespace navidrive::clip {
namespace {

using navidrive::testing::ReadJson;
using navidrive::testing::ReadJsonl;

const std::string kData = "../shared/data";

std::string TempDir(const std::string& name) {
  auto dir = std::filesystem::temp_directory_path() / ("navidrive_clip_test_" + std::to_string(::getpid())) / name;
  std::filesystem::create_directories(dir);
  return dir.string();
}

// Reads string columns of a shard into vectors.
std::map<std::string, std::vector<std::string>> ReadStrings(const std::string& path, std::vector<std::string> cols) {
  std::map<std::string, std::vector<std::string>> out;
  auto reader = shard::ShardReader::Open(path);
  EXPECT_TRUE(reader.ok()) << reader.status().ToString();
  if (!reader.ok()) return out;
  for (int b = 0; b < (*reader)->num_batches(); ++b) {
    auto batch = (*reader)->ReadBatch(b);
    for (const std::string& c : cols) {
      auto view = shard::AsString(batch->column((*reader)->ColumnIndex(c).value())).value();
      for (int64_t i = 0; i < batch->num_rows; ++i) out[c].emplace_back(view[i]);
    }
  }
  return out;
}

// keyframe_time_s computed here from the tables: each sample's LIDAR_TOP keyframe ego pose
// timestamp, the scene's samples in time order; per window (keyed by its current sample), the 4
// past then 12 future times minus the current one, in seconds.
std::map<std::string, std::vector<double>> IndependentKeyframeTimes(const std::string& dir) {
  std::map<std::string, std::string> sensor_channel, cs_channel;
  for (const auto& s : ReadJson(dir + "/sensor.json")) sensor_channel[s["token"]] = s["channel"];
  for (const auto& c : ReadJson(dir + "/calibrated_sensor.json")) cs_channel[c["token"]] = sensor_channel[c["sensor_token"]];
  std::map<std::string, int64_t> pose_time, sample_time;
  for (const auto& e : ReadJson(dir + "/ego_pose.json")) pose_time[e["token"]] = e["timestamp"].get<int64_t>();
  for (const auto& d : ReadJson(dir + "/sample_data.json"))
    if (d["is_key_frame"].get<bool>() && cs_channel[d["calibrated_sensor_token"]] == "LIDAR_TOP")
      sample_time[d["sample_token"]] = pose_time.at(d["ego_pose_token"]);
  std::map<std::string, std::vector<std::pair<int64_t, std::string>>> scene_samples;
  for (const auto& s : ReadJson(dir + "/sample.json"))
    scene_samples[s["scene_token"]].emplace_back(s["timestamp"].get<int64_t>(), s["token"]);
  std::map<std::string, std::vector<double>> out;
  for (auto& [scene, list] : scene_samples) {
    std::sort(list.begin(), list.end());
    for (int c = 4; c + 12 < static_cast<int>(list.size()); ++c) {
      std::vector<double>& t = out[list[c].second];
      for (int k = c - 4; k <= c + 12; ++k) {
        if (k != c) t.push_back(static_cast<double>(sample_time.at(list[k].second) - sample_time.at(list[c].second)) * 1e-6);
      }
    }
  }
  return out;
}

TEST(Slice, Scene0916MatchesReleasedRecords) {
  const std::string root = kData + "/nuscenes-scene-0916";
  const std::string records = kData + "/navidrive-reasons/nuscenes_reasons_mini_val_Qwen_8B.jsonl";
  if (!std::filesystem::exists(root) || !std::filesystem::exists(records)) GTEST_SKIP() << "real data absent";
  const std::string dir = TempDir("s0916");
  SliceOptions o;
  o.dataroot = root;
  o.version = "v1.0-mini";
  o.split = "mini_val";  // scene-0103 is not in this dataroot: counted as missing
  o.out_path = dir + "/clips.arrow";
  const std::string jsonl = dir + "/clips.jsonl";
  SliceStats stats;
  const Status st = release::SliceWithRecords(o, jsonl, &stats);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(stats.windows, 25);
  EXPECT_EQ(stats.scenes_missing, 1);
  EXPECT_GT(stats.agents, 0);

  std::map<std::string, nlohmann::json> released;
  for (auto& r : ReadJsonl(records)) released[r["token"][0]] = r;
  const auto ours = ReadJsonl(jsonl);
  ASSERT_EQ(ours.size(), 25u);
  for (const auto& r : ours) {
    const std::string token = r["token"][0];
    SCOPED_TRACE(token);
    ASSERT_TRUE(released.count(token));
    const auto& ref = released[token];
    EXPECT_EQ(r["wp_past"], ref["wp_past"]);
    EXPECT_EQ(r["wp_future"], ref["wp_future"]);
    EXPECT_EQ(r["command"], ref["command"]);
    EXPECT_EQ(r["image_paths"], ref["image_paths"]);
  }
  // The shard: declared schema, same tokens in the same order, image paths as in the JSONL.
  auto reader = shard::ShardReader::Open(o.out_path);
  ASSERT_TRUE(reader.ok());
  EXPECT_TRUE(shard::CheckDeclared((*reader)->schema(), o.out_path, "clips").ok());
  const auto cols = ReadStrings(o.out_path, {"token", "scene_name", "ego_state_source"});
  ASSERT_EQ(cols.at("token").size(), 25u);
  for (size_t i = 0; i < 25; ++i) {
    EXPECT_EQ(cols.at("token")[i], ours[i]["token"][0].get<std::string>());
    EXPECT_EQ(cols.at("scene_name")[i], "scene-0916");
    EXPECT_EQ(cols.at("ego_state_source")[i], "ego_pose");  // no can_bus/ in this dataroot
  }
  // keyframe_time_s: the tables' own timestamps, and not all on the nominal 0.5 s grid.
  const auto expected = IndependentKeyframeTimes(root + "/v1.0-mini");
  int64_t rows = 0, off_grid = 0;
  for (int b = 0; b < (*reader)->num_batches(); ++b) {
    auto batch = (*reader)->ReadBatch(b);
    ASSERT_TRUE(batch.ok());
    auto tokens = shard::AsString(batch->column((*reader)->ColumnIndex("token").value())).value();
    auto times = shard::AsFlatFixedSizeList<double>(batch->column((*reader)->ColumnIndex("keyframe_time_s").value()), 16);
    ASSERT_TRUE(times.ok()) << times.status().ToString();
    for (int64_t i = 0; i < batch->num_rows; ++i, ++rows) {
      const std::string token(tokens[i]);
      ASSERT_TRUE(expected.count(token)) << token;
      const std::vector<double>& want = expected.at(token);
      for (int k = 0; k < 16; ++k) {
        EXPECT_NEAR((*times)[16 * i + k], want[k], 1e-9) << token << " keyframe " << k;
        const double nominal = k < 4 ? -0.5 * (4 - k) : 0.5 * (k - 3);
        if (std::abs(want[k] - nominal) > 0.02) ++off_grid;
      }
    }
  }
  EXPECT_EQ(rows, 25);
  EXPECT_GT(off_grid, 0);
}

// An independent slicer (nlohmann + its own quaternion math) for the last future waypoint and
// the paper's endpoint rule on 2-decimal values.
std::map<std::string, std::string> IndependentCommands(const std::string& dir, std::map<std::string, int>* windows) {
  std::map<std::string, std::string> sensor_channel, cs_channel;
  for (const auto& s : ReadJson(dir + "/sensor.json")) sensor_channel[s["token"]] = s["channel"];
  for (const auto& c : ReadJson(dir + "/calibrated_sensor.json")) cs_channel[c["token"]] = sensor_channel[c["sensor_token"]];
  std::map<std::string, std::array<double, 7>> poses;  // ego_pose token -> t, q
  for (const auto& e : ReadJson(dir + "/ego_pose.json")) {
    poses[e["token"]] = {e["translation"][0], e["translation"][1], e["translation"][2], e["rotation"][0],
                         e["rotation"][1],    e["rotation"][2],    e["rotation"][3]};
  }
  std::map<std::string, std::array<double, 7>> sample_pose;
  for (const auto& d : ReadJson(dir + "/sample_data.json"))
    if (d["is_key_frame"].get<bool>() && cs_channel[d["calibrated_sensor_token"]] == "LIDAR_TOP")
      sample_pose[d["sample_token"]] = poses[d["ego_pose_token"]];
  std::map<std::string, std::string> scene_name;
  for (const auto& s : ReadJson(dir + "/scene.json")) scene_name[s["token"]] = s["name"];
  std::map<std::string, std::vector<std::pair<int64_t, std::string>>> scene_samples;
  for (const auto& s : ReadJson(dir + "/sample.json"))
    scene_samples[s["scene_token"]].emplace_back(s["timestamp"].get<int64_t>(), s["token"]);
  auto rot = [](const std::array<double, 7>& p, double m[3][3]) {
    const double w = p[3], x = p[4], y = p[5], z = p[6];
    const double n = std::sqrt(w * w + x * x + y * y + z * z);
    const double a = w / n, b = x / n, c = y / n, d = z / n;
    m[0][0] = a * a + b * b - c * c - d * d, m[0][1] = 2 * (b * c - a * d), m[0][2] = 2 * (b * d + a * c);
    m[1][0] = 2 * (b * c + a * d), m[1][1] = a * a - b * b + c * c - d * d, m[1][2] = 2 * (c * d - a * b);
    m[2][0] = 2 * (b * d - a * c), m[2][1] = 2 * (c * d + a * b), m[2][2] = a * a - b * b - c * c + d * d;
  };
  auto two = [](double v) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%.2f", static_cast<double>(static_cast<float>(v)));
    return std::stod(buf);
  };
  std::map<std::string, std::string> out;
  for (auto& [scene_token, list] : scene_samples) {
    std::sort(list.begin(), list.end());
    const int n = static_cast<int>(list.size());
    (*windows)[scene_name[scene_token]] = std::max(0, n - 16);
    for (int c = 4; c + 12 < n; ++c) {
      const auto& cur = sample_pose.at(list[c].second);
      const auto& end = sample_pose.at(list[c + 12].second);
      double m[3][3];
      rot(cur, m);
      const double d[3] = {end[0] - cur[0], end[1] - cur[1], end[2] - cur[2]};
      const double x = two(m[0][0] * d[0] + m[1][0] * d[1] + m[2][0] * d[2]);
      const double y = two(m[0][1] * d[0] + m[1][1] * d[1] + m[2][1] * d[2]);
      std::string cmd = x <= 5 ? "Decelerate_Stop"
                        : y > 5 ? "Hard_Left"
                        : y > 2 ? "Slight_Left"
                        : y >= -2 ? "Keep_Straight"
                        : y >= -5 ? "Slight_Right"
                                  : "Hard_Right";
      out[list[c].second] = cmd;
    }
  }
  return out;
}

TEST(Slice, TrajTrainWindowsAndCommandHistogram) {
  const std::string root = kData + "/nuscenes-traj-train";
  if (!std::filesystem::exists(root)) GTEST_SKIP() << root << " absent";
  const std::string dir = TempDir("traj");
  SliceOptions o;
  o.dataroot = root;
  o.version = "v1.0-trainval";
  o.split = "train";
  o.out_path = dir + "/clips.arrow";
  SliceStats stats;
  const Status st = RunSlice(o, &stats);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(stats.windows, 16930);
  EXPECT_EQ(stats.scenes_used, 700);
  EXPECT_EQ(stats.windows_ego_pose, 16930);  // no CAN bus in this dataroot
  // Heading jumps recounted from the shard's own relative yaws (past, current 0, future): 22
  // windows, all of scene-0945, whose pose flips by ~pi at a standstill; no other scene turns by
  // more than 1.5 rad in half a second.
  std::map<std::string, int> jump_windows;
  {
    auto reader = shard::ShardReader::Open(o.out_path);
    ASSERT_TRUE(reader.ok());
    for (int b = 0; b < (*reader)->num_batches(); ++b) {
      auto batch = (*reader)->ReadBatch(b);
      auto scene = shard::AsString(batch->column((*reader)->ColumnIndex("scene_name").value())).value();
      auto past = shard::AsFlatFixedSizeList<double>(batch->column((*reader)->ColumnIndex("wp_past").value()), 12).value();
      auto fut = shard::AsFlatFixedSizeList<double>(batch->column((*reader)->ColumnIndex("wp_future").value()), 36).value();
      for (int64_t i = 0; i < batch->num_rows; ++i) {
        std::vector<double> yaw;
        for (int k = 0; k < 4; ++k) yaw.push_back(past.values[12 * i + 3 * k + 2]);
        yaw.push_back(0);
        for (int k = 0; k < 12; ++k) yaw.push_back(fut.values[36 * i + 3 * k + 2]);
        double worst = 0;
        for (size_t k = 0; k + 1 < yaw.size(); ++k) {
          worst = std::max(worst, std::abs(std::remainder(yaw[k + 1] - yaw[k], 2 * M_PI)));
        }
        if (worst > 1.5) ++jump_windows[std::string(scene[i])];
      }
    }
  }
  EXPECT_EQ(jump_windows, (std::map<std::string, int>{{"scene-0945", 22}}));
  EXPECT_EQ(stats.windows_heading_jump, 22);

  command::LabelerOptions lo;
  lo.clips_path = o.out_path;
  lo.out_path = dir + "/commands.arrow";
  command::LabelerStats ls;
  ASSERT_TRUE(command::RunLabeler(lo, &ls).ok());

  std::map<std::string, int> expected_windows;
  const auto expected = IndependentCommands(root + "/v1.0-trainval", &expected_windows);
  // Per-scene counts = nbr_samples - 16.
  std::map<std::string, int> nbr;
  for (const auto& s : ReadJson(root + "/v1.0-trainval/scene.json")) nbr[s["name"]] = s["nbr_samples"].get<int>() - 16;
  const auto clips = ReadStrings(o.out_path, {"token", "scene_name"});
  std::map<std::string, int> got_windows;
  for (const auto& name : clips.at("scene_name")) ++got_windows[name];
  EXPECT_EQ(got_windows, nbr);
  EXPECT_EQ(got_windows, expected_windows);

  const auto commands = ReadStrings(lo.out_path, {"token", "command"});
  ASSERT_EQ(commands.at("token"), clips.at("token"));
  std::map<std::string, int> hist_ours, hist_expected;
  int disagree = 0;
  for (size_t i = 0; i < commands.at("token").size(); ++i) {
    ++hist_ours[commands.at("command")[i]];
    const auto it = expected.find(commands.at("token")[i]);
    ASSERT_NE(it, expected.end());
    disagree += it->second != commands.at("command")[i];
  }
  for (const auto& [t, c] : expected) ++hist_expected[c];
  EXPECT_EQ(disagree, 0);
  EXPECT_EQ(hist_ours, hist_expected);
  // Pinned from the independent computation above, so a drift in either shows.
  const std::map<std::string, int> pinned = {{"Decelerate_Stop", 3189}, {"Hard_Left", 1435}, {"Hard_Right", 1613},
                                             {"Keep_Straight", 8592},   {"Slight_Left", 1051}, {"Slight_Right", 1050}};
  EXPECT_EQ(hist_expected, pinned);
  std::string line;
  for (const auto& [c, n] : hist_ours) line += c + "=" + std::to_string(n) + " ";
  std::printf("traj-train command histogram: %s\n", line.c_str());

  o.drop_heading_jumps = true;
  o.agents = false;
  o.out_path = dir + "/clips_dropped.arrow";
  ASSERT_TRUE(RunSlice(o, &stats).ok());
  EXPECT_EQ(stats.windows, 16930 - 22);
  EXPECT_EQ(stats.windows_dropped, 22);
}

// The agents column checked independently of lib/nusc and lib/clip: on a small nusc-synth
// dataroot (some annotations re-marked visibility 1 so that filter has work to do), the expected
// agents of a few clips are recomputed straight from the JSON tables with nlohmann-json and this
// test's own geometry, and compared field by field (and in order) with the shard's.
struct Box {
  int frame;
  std::string instance, category;
  double x, y, z, w, l, h, yaw, dist;
  int visibility;
};

TEST(Slice, AgentsColumnMatchesAnIndependentComputation) {
  const std::string root = TempDir("agents") + "/synth";
  synth::SynthOptions so;
  so.out_dir = root;
  so.num_scenes = 3;
  so.seed = 11;
  so.images = 0;
  so.overwrite = true;
  ASSERT_TRUE(synth::RunSynth(so, nullptr).ok());
  const std::string tables = root + "/v1.0-mini";
  // Every 7th annotation becomes visibility 1 (synth only writes 1 beyond 35 m).
  nlohmann::json anns = ReadJson(tables + "/sample_annotation.json");
  for (size_t i = 0; i < anns.size(); i += 7) anns[i]["visibility_token"] = "1";
  std::ofstream(tables + "/sample_annotation.json") << anns.dump();

  SliceOptions o;
  o.dataroot = root;
  o.version = "v1.0-mini";
  o.out_path = TempDir("agents") + "/clips.arrow";
  SliceStats stats;
  const Status st = RunSlice(o, &stats);
  ASSERT_TRUE(st.ok()) << st.ToString();
  ASSERT_EQ(stats.windows, 3 * (40 - 16));

  // --- independent expectation --------------------------------------------------------------
  std::map<std::string, std::string> channel_of_sensor, channel_of_cs;
  for (const auto& s : ReadJson(tables + "/sensor.json")) channel_of_sensor[s["token"]] = s["channel"];
  for (const auto& c : ReadJson(tables + "/calibrated_sensor.json"))
    channel_of_cs[c["token"]] = channel_of_sensor[c["sensor_token"]];
  struct P {
    double t[3], q[4];
  };
  std::map<std::string, P> ego;
  for (const auto& e : ReadJson(tables + "/ego_pose.json")) {
    P p;
    for (int i = 0; i < 3; ++i) p.t[i] = e["translation"][i];
    for (int i = 0; i < 4; ++i) p.q[i] = e["rotation"][i];
    ego[e["token"]] = p;
  }
  std::map<std::string, P> lidar_pose;  // sample token -> LIDAR_TOP ego pose
  for (const auto& d : ReadJson(tables + "/sample_data.json"))
    if (d["is_key_frame"].get<bool>() && channel_of_cs[d["calibrated_sensor_token"]] == "LIDAR_TOP")
      lidar_pose[d["sample_token"]] = ego.at(d["ego_pose_token"]);
  std::map<std::string, std::string> category_name, instance_category;
  for (const auto& c : ReadJson(tables + "/category.json")) category_name[c["token"]] = c["name"];
  for (const auto& i : ReadJson(tables + "/instance.json")) instance_category[i["token"]] = category_name[i["category_token"]];
  std::map<std::string, std::vector<const nlohmann::json*>> sample_anns;  // in table order
  for (const auto& a : anns) sample_anns[a["sample_token"]].push_back(&a);
  std::map<std::string, std::vector<std::pair<int64_t, std::string>>> scene_samples;
  for (const auto& s : ReadJson(tables + "/sample.json"))
    scene_samples[s["scene_token"]].emplace_back(s["timestamp"].get<int64_t>(), s["token"]);
  std::map<std::string, std::pair<std::string, int>> where;  // clip token -> (scene token, keyframe index)
  for (auto& [scene, list] : scene_samples) {
    std::sort(list.begin(), list.end());
    for (int c = 4; c + 12 < static_cast<int>(list.size()); ++c) where[list[c].second] = {scene, c};
  }
  // World -> frame of pose p: R(q)^T (x - t), R from the unit quaternion (w, x, y, z).
  auto matrix = [](const P& p, double m[3][3]) {
    const double n = std::sqrt(p.q[0] * p.q[0] + p.q[1] * p.q[1] + p.q[2] * p.q[2] + p.q[3] * p.q[3]);
    const double a = p.q[0] / n, b = p.q[1] / n, c = p.q[2] / n, d = p.q[3] / n;
    m[0][0] = a * a + b * b - c * c - d * d, m[0][1] = 2 * (b * c - a * d), m[0][2] = 2 * (b * d + a * c);
    m[1][0] = 2 * (b * c + a * d), m[1][1] = a * a - b * b + c * c - d * d, m[1][2] = 2 * (c * d - a * b);
    m[2][0] = 2 * (b * d - a * c), m[2][1] = 2 * (c * d + a * b), m[2][2] = a * a - b * b - c * c + d * d;
  };
  auto local = [&](const P& frame, const double x[3], double out[3]) {
    double m[3][3];
    matrix(frame, m);
    const double d[3] = {x[0] - frame.t[0], x[1] - frame.t[1], x[2] - frame.t[2]};
    for (int i = 0; i < 3; ++i) out[i] = m[0][i] * d[0] + m[1][i] * d[1] + m[2][i] * d[2];
  };
  auto heading = [&](const P& p) {  // yaw of the pose's x axis in the world
    double m[3][3];
    matrix(p, m);
    return std::atan2(m[1][0], m[0][0]);
  };
  int dropped_visibility = 0, dropped_radius = 0;
  auto expected = [&](const std::string& token) {
    const auto& [scene, c] = where.at(token);
    const auto& list = scene_samples.at(scene);
    const P& cur = lidar_pose.at(list[c].second);
    std::vector<Box> out;
    for (int f = 0; f <= 12; ++f) {
      const P& own = lidar_pose.at(list[c + f].second);
      std::vector<Box> frame;
      for (const nlohmann::json* a : sample_anns[list[c + f].second]) {
        double t[3], p_own[3], p_cur[3];
        for (int i = 0; i < 3; ++i) t[i] = (*a)["translation"][i];
        local(own, t, p_own);
        const double dist = std::hypot(p_own[0], p_own[1]);
        const int vis = std::stoi((*a)["visibility_token"].get<std::string>());
        if (vis < 2) {
          ++dropped_visibility;
          continue;
        }
        if (dist > 30.0) {
          ++dropped_radius;
          continue;
        }
        local(cur, t, p_cur);
        P box;
        for (int i = 0; i < 4; ++i) box.q[i] = (*a)["rotation"][i];
        double yaw = heading(box) - heading(cur);  // planar poses: the relative heading
        yaw = std::atan2(std::sin(yaw), std::cos(yaw));
        frame.push_back({f, (*a)["instance_token"], instance_category.at((*a)["instance_token"]), p_cur[0], p_cur[1],
                         p_cur[2], (*a)["size"][0], (*a)["size"][1], (*a)["size"][2], yaw, dist, vis});
      }
      std::stable_sort(frame.begin(), frame.end(), [](const Box& a, const Box& b) { return a.dist < b.dist; });
      out.insert(out.end(), frame.begin(), frame.end());
    }
    return out;
  };

  // --- the shard's agents of a few clips (first, middle and last of each scene) ---------------
  auto reader = shard::ShardReader::Open(o.out_path);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  ASSERT_EQ((*reader)->num_batches(), 1);
  auto batch = (*reader)->ReadBatch(0);
  auto tokens = shard::AsString(batch->column((*reader)->ColumnIndex("token").value())).value();
  auto list = shard::AsList(batch->column((*reader)->ColumnIndex("agents").value())).value();
  const shard::ArrayData& s = *list.child;
  ASSERT_EQ(s.children.size(), 11u);
  auto frame = shard::AsNumeric<int8_t>(s.children[0]).value();
  auto instance = shard::AsString(s.children[1]).value();
  auto category = shard::AsString(s.children[2]).value();
  std::vector<shard::NumericView<double>> num;  // x, y, z, width, length, height, yaw
  for (int i = 3; i <= 9; ++i) num.push_back(shard::AsNumeric<double>(s.children[i]).value());
  auto visibility = shard::AsNumeric<int8_t>(s.children[10]).value();
  int checked_clips = 0, checked_boxes = 0, future_boxes = 0;
  for (int64_t row = 0; row < batch->num_rows; ++row) {
    if (row % 24 != 0 && row % 24 != 11 && row % 24 != 23) continue;
    const std::string token(tokens[row]);
    SCOPED_TRACE(token);
    const std::vector<Box> want = expected(token);
    ASSERT_EQ(list.size(row), static_cast<int64_t>(want.size()));
    for (size_t j = 0; j < want.size(); ++j) {
      const int64_t i = list.begin(row) + static_cast<int64_t>(j);
      const Box& b = want[j];
      SCOPED_TRACE(b.instance + " frame " + std::to_string(b.frame));
      EXPECT_EQ(frame[i], b.frame);
      EXPECT_EQ(instance[i], b.instance);
      EXPECT_EQ(category[i], b.category);
      EXPECT_NEAR(num[0][i], b.x, 1e-6);
      EXPECT_NEAR(num[1][i], b.y, 1e-6);
      EXPECT_NEAR(num[2][i], b.z, 1e-6);
      EXPECT_EQ(num[3][i], b.w);
      EXPECT_EQ(num[4][i], b.l);
      EXPECT_EQ(num[5][i], b.h);
      EXPECT_NEAR(num[6][i], b.yaw, 1e-9);
      EXPECT_EQ(visibility[i], b.visibility);
      EXPECT_GE(visibility[i], 2);
      future_boxes += b.frame > 0;
      ++checked_boxes;
    }
    ++checked_clips;
  }
  EXPECT_EQ(checked_clips, 9);
  // The test is not vacuous: boxes at future keyframes, and both filters dropped some.
  EXPECT_GT(checked_boxes, 100);
  EXPECT_GT(future_boxes, checked_boxes / 2);
  EXPECT_GT(dropped_visibility, 20);
  EXPECT_GT(dropped_radius, 20);
  std::printf("agents: %d clips, %d boxes (%d future) equal; dropped %d for visibility < 2, %d beyond 30 m\n",
              checked_clips, checked_boxes, future_boxes, dropped_visibility, dropped_radius);
}

// One keyframe's ego pose turned by pi about z (the flip scene-0945 has): every window holding
// that keyframe spans two impossible heading steps. By hand: 40 keyframes give windows c = 4..27;
// those holding keyframe 20 are c = 8..24 (17), the rest c = 4..7 and 25..27 (7).
// Scene names and --version reach the clips shard's params as JSON strings: quotes, a backslash
// and a newline in them must come back as they went in.
TEST(Slice, ParamsHoldAnyNameAsValidJson) {
  const std::string dir = TempDir("odd-names");
  synth::SynthOptions so;
  so.out_dir = dir + "/synth";
  so.num_scenes = 1;
  so.images = 0;
  so.overwrite = true;
  ASSERT_TRUE(synth::RunSynth(so, nullptr).ok());
  const std::string version = "v1.0 \"mini\"\\\nnext line";
  std::filesystem::rename(so.out_dir + "/v1.0-mini", so.out_dir + "/" + version);
  const std::string scene_table = so.out_dir + "/" + version + "/scene.json";
  nlohmann::json scenes = ReadJson(scene_table);
  const std::string name = "scene-\"0001\" \\ a\nb";
  scenes[0]["name"] = name;
  std::ofstream(scene_table) << scenes.dump();

  SliceOptions o;
  o.dataroot = so.out_dir;
  o.version = version;
  o.scenes = {name};
  o.out_path = dir + "/clips.arrow";
  const Status st = RunSlice(o, nullptr);
  ASSERT_TRUE(st.ok()) << st.ToString();
  auto r = shard::ShardReader::Open(o.out_path);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const nlohmann::json params = nlohmann::json::parse(shard::ShardMetadata::FromSchema((*r)->schema()).params_json);
  EXPECT_EQ(params["version"], version);
  ASSERT_EQ(params["scenes"].size(), 1u);
  EXPECT_EQ(params["scenes"][0], name);
}

TEST(Slice, HeadingJumpWindowsCountedAndDropped) {
  const std::string dir = TempDir("headingjump");
  const std::string root = dir + "/synth";
  synth::SynthOptions so;
  so.out_dir = root;
  so.num_scenes = 1;
  so.seed = 5;
  so.images = 0;
  so.sweeps = false;
  so.can_bus = false;
  so.agents_per_scene = 0;
  so.overwrite = true;
  ASSERT_TRUE(synth::RunSynth(so, nullptr).ok());
  const std::string tables = root + "/v1.0-mini";
  std::vector<std::pair<int64_t, std::string>> samples;
  for (const auto& s : ReadJson(tables + "/sample.json")) samples.emplace_back(s["timestamp"].get<int64_t>(), s["token"]);
  ASSERT_EQ(samples.size(), 40u);
  std::sort(samples.begin(), samples.end());
  const std::string flipped = samples[20].second;
  std::set<std::string> poses;
  for (const auto& d : ReadJson(tables + "/sample_data.json")) {
    if (d["sample_token"] == flipped && d["is_key_frame"].get<bool>()) poses.insert(d["ego_pose_token"]);
  }
  ASSERT_FALSE(poses.empty());
  nlohmann::json ego = ReadJson(tables + "/ego_pose.json");
  for (auto& e : ego) {
    if (!poses.count(e["token"])) continue;
    const double w = e["rotation"][0], x = e["rotation"][1], y = e["rotation"][2], z = e["rotation"][3];
    e["rotation"] = {-z, y, -x, w};  // q * (0, 0, 0, 1): a half turn about the vertical
  }
  std::ofstream(tables + "/ego_pose.json") << ego.dump();

  std::vector<std::string> expected_kept;
  for (int c = 4; c <= 27; ++c) {
    if (c < 8 || c > 24) expected_kept.push_back(samples[c].second);
  }
  SliceOptions o;
  o.dataroot = root;
  o.version = "v1.0-mini";
  o.agents = false;
  o.out_path = dir + "/kept.arrow";
  SliceStats stats;
  ASSERT_TRUE(RunSlice(o, &stats).ok());
  EXPECT_EQ(stats.windows, 24);
  EXPECT_EQ(stats.windows_heading_jump, 17);
  EXPECT_EQ(stats.windows_dropped, 0);

  o.drop_heading_jumps = true;
  o.out_path = dir + "/dropped.arrow";
  ASSERT_TRUE(RunSlice(o, &stats).ok());
  EXPECT_EQ(stats.windows, 7);
  EXPECT_EQ(stats.windows_heading_jump, 17);
  EXPECT_EQ(stats.windows_dropped, 17);
  EXPECT_EQ(ReadStrings(o.out_path, {"token"}).at("token"), expected_kept);

  o.max_heading_step_rad = 0;  // no check
  o.out_path = dir + "/unchecked.arrow";
  ASSERT_TRUE(RunSlice(o, &stats).ok());
  EXPECT_EQ(stats.windows, 24);
  EXPECT_EQ(stats.windows_heading_jump, 0);

  o.max_heading_step_rad = -1;
  const Status st = RunSlice(o, &stats);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("--max-heading-step"), std::string::npos) << st.ToString();
}

TEST(Slice, CanBusRequiredFailsWithoutPartialShard) {
  const std::string root = kData + "/nuscenes-scene-0916";
  if (!std::filesystem::exists(root)) GTEST_SKIP() << root << " absent";
  const std::string dir = TempDir("canreq");
  SliceOptions o;
  o.dataroot = root;
  o.version = "v1.0-mini";
  o.out_path = dir + "/clips.arrow";
  o.ego_state = EgoStateMode::kCanBus;
  const Status st = RunSlice(o, nullptr);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("scene-0916_pose.json"), std::string::npos) << st.ToString();
  EXPECT_FALSE(std::filesystem::exists(o.out_path));
  EXPECT_TRUE(std::filesystem::is_empty(dir));
}

// A CAN file whose only message is far from every keyframe: an error naming the file and the
// keyframe token when CAN is required, a counted fallback to ego-pose differences otherwise.
TEST(Slice, CanFileWithoutNearbyMessages) {
  const std::string src = kData + "/nuscenes-scene-0916";
  if (!std::filesystem::exists(src)) GTEST_SKIP() << src << " absent";
  const std::string root = TempDir("cangap");
  std::filesystem::remove_all(root + "/v1.0-mini");
  std::filesystem::create_directory_symlink(std::filesystem::absolute(src + "/v1.0-mini"), root + "/v1.0-mini");
  std::filesystem::create_directories(root + "/can_bus");
  std::ofstream(root + "/can_bus/scene-0916_pose.json")
      << R"([{"accel": [0, 0, 9.8], "orientation": [1, 0, 0, 0], "pos": [0, 0, 0], "rotation_rate": [0, 0, 0], "utime": 1000, "vel": [1, 0, 0]}])";
  SliceOptions o;
  o.dataroot = root;
  o.version = "v1.0-mini";
  o.out_path = root + "/clips.arrow";
  o.ego_state = EgoStateMode::kCanBus;
  Status st = RunSlice(o, nullptr);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("scene-0916_pose.json"), std::string::npos) << st.ToString();
  EXPECT_NE(st.message().find("keyframe"), std::string::npos) << st.ToString();
  EXPECT_FALSE(std::filesystem::exists(o.out_path));
  o.ego_state = EgoStateMode::kAuto;
  SliceStats stats;
  st = RunSlice(o, &stats);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(stats.can_gap_fallbacks, 25);
  EXPECT_EQ(stats.windows_ego_pose, 25);
}

TEST(Slice, OptionsCheck) {
  SliceOptions o;
  EXPECT_EQ(o.Check().message(), "--dataroot is required");
  o.dataroot = "x";
  o.out_path = "y";
  EXPECT_TRUE(o.Check().ok()) << o.Check().message();
  o.split = "nope";
  EXPECT_EQ(o.Check().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(o.Check().message().find("--split must be one of"), std::string::npos) << o.Check().message();
}

TEST(Jsonl, FormatsLikeTheReleasedRecords) {
  const double wp[12] = {-7.274, -2.3, 0.644, 0.0, -0.001, 0.005, 1, 2, 3, 4, 5, 6};
  EXPECT_EQ(release::FormatWaypoints(wp, 2), "(-7.27, -2.30, 0.64), (0.00, -0.00, 0.00)");  // float(0.005) < 0.005
  EXPECT_EQ(release::FormatRounded(4.1666), "4.17");
  EXPECT_EQ(release::FormatRounded(3.0), "3.0");
  EXPECT_EQ(release::FormatRounded(-0.001), "-0.0");
}

TEST(Import, ReleasedMiniRecordsAndUnusableRows) {
  const std::string records = kData + "/navidrive-reasons/nuscenes_reasons_mini_Qwen_8B.jsonl";
  if (!std::filesystem::exists(records)) GTEST_SKIP() << records << " absent";
  const std::string dir = TempDir("import");
  // The released file plus three broken lines.
  std::string text;
  {
    std::ifstream in(records);
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  const std::string first_line = text.substr(0, text.find('\n'));
  text += "{not json\n";
  text += first_line + "\n";  // duplicate token
  text += R"({"token": ["x"], "command": "<Fly>", "wp_past": "", "wp_future": "", "vel_val": 1, "acc_val": [0, 0], "yr_val": 0})" "\n";
  const std::string input = dir + "/in.jsonl";
  std::ofstream(input) << text;
  release::ImportOptions o;
  o.jsonl_path = input;
  o.out_dir = dir + "/out";
  release::ImportStats stats;
  const Status st = release::ImportNavidrive(o, &stats);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(stats.rows, 195);
  EXPECT_EQ(stats.lines, 198);
  EXPECT_EQ(stats.unusable["malformed JSON"], 1);
  EXPECT_EQ(stats.unusable["duplicate token"], 1);
  EXPECT_EQ(stats.unusable["unknown command"], 1);
  for (const char* kind : {"clips", "commands", "reasons", "actions"}) {
    const std::string path = o.out_dir + "/" + kind + ".arrow";
    auto reader = shard::ShardReader::Open(path);
    ASSERT_TRUE(reader.ok()) << kind;
    EXPECT_EQ((*reader)->num_rows(), 195) << kind;
    EXPECT_TRUE(shard::CheckDeclared((*reader)->schema(), path, kind).ok()) << kind;
  }
  const auto released = ReadJsonl(records);
  const auto cmds = ReadStrings(o.out_dir + "/commands.arrow", {"token", "command"});
  const auto reasons = ReadStrings(o.out_dir + "/reasons.arrow", {"text"});
  for (size_t i = 0; i < released.size(); ++i) {
    EXPECT_EQ(cmds.at("token")[i], released[i]["token"][0].get<std::string>());
    EXPECT_EQ("<" + cmds.at("command")[i] + ">", released[i]["command"].get<std::string>());
    EXPECT_EQ(reasons.at("text")[i], released[i]["reasons"][0].get<std::string>());
  }
  // wp_future values parse back to the record's numbers; actions have 11 pairs.
  auto reader = shard::ShardReader::Open(o.out_dir + "/clips.arrow");
  auto batch = (*reader)->ReadBatch(0);
  auto fut = shard::AsFlatFixedSizeList<double>(batch->column((*reader)->ColumnIndex("wp_future").value()), 36).value();
  EXPECT_EQ(fut[0], 2.12);  // first record: "(2.12, ..."
  auto areader = shard::ShardReader::Open(o.out_dir + "/actions.arrow");
  auto abatch = (*areader)->ReadBatch(0);
  auto list = shard::AsList(abatch->column(1)).value();
  for (int64_t i = 0; i < abatch->num_rows; ++i) EXPECT_EQ(list.size(i), 11);
}

}  // namespace
}  // namespace navidrive::clip
