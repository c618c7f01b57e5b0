// nusc-slice --protocol keyframe: one clip per keyframe sample, with the keyframes it holds and the
// keyframe_valid mask, checked against the tables read here with nlohmann (not the slicer's code).
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <regex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "clip/clips_shard.h"
#include "clip/slicer.h"
#include "command/labeler.h"
#include "common/json_files.h"
#include "synth/synth.h"

namespace navidrive::clip {
namespace {

using navidrive::testing::ReadJson;

std::string TempDir(const std::string& name) {
  auto dir = std::filesystem::temp_directory_path() / ("navidrive_keyframe_test_" + std::to_string(::getpid())) / name;
  std::filesystem::create_directories(dir);
  return dir.string();
}

std::string Synth(const std::string& name, bool can_bus) {
  synth::SynthOptions so;
  so.out_dir = TempDir(name) + "/synth";
  so.num_scenes = 3;
  so.seed = 5;
  so.images = 0;
  so.can_bus = can_bus;
  so.overwrite = true;
  const Status st = synth::RunSynth(so, nullptr);
  EXPECT_TRUE(st.ok()) << st.ToString();
  return so.out_dir;
}

// A LIDAR_TOP keyframe ego pose in 2D: position and heading from the quaternion (w, x, y, z).
struct Pose2 {
  double x = 0, y = 0, yaw = 0;
  int64_t t = 0;
};

// Per scene token, its samples' tokens and LIDAR_TOP ego poses in time order.
struct Scenes {
  std::map<std::string, std::vector<std::string>> tokens;
  std::map<std::string, Pose2> pose_of_sample;
  int64_t samples = 0;
};

Scenes ReadScenes(const std::string& tables) {
  std::map<std::string, std::string> sensor_channel, cs_channel;
  for (const auto& s : ReadJson(tables + "/sensor.json")) sensor_channel[s["token"]] = s["channel"];
  for (const auto& c : ReadJson(tables + "/calibrated_sensor.json")) cs_channel[c["token"]] = sensor_channel[c["sensor_token"]];
  std::map<std::string, Pose2> ego;
  for (const auto& e : ReadJson(tables + "/ego_pose.json")) {
    const double w = e["rotation"][0], x = e["rotation"][1], y = e["rotation"][2], z = e["rotation"][3];
    ego[e["token"]] = {e["translation"][0], e["translation"][1],
                       std::atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)), e["timestamp"].get<int64_t>()};
  }
  Scenes out;
  for (const auto& d : ReadJson(tables + "/sample_data.json")) {
    if (d["is_key_frame"].get<bool>() && cs_channel[d["calibrated_sensor_token"]] == "LIDAR_TOP") {
      out.pose_of_sample[d["sample_token"]] = ego.at(d["ego_pose_token"]);
    }
  }
  std::map<std::string, std::vector<std::pair<int64_t, std::string>>> by_scene;
  for (const auto& s : ReadJson(tables + "/sample.json")) {
    by_scene[s["scene_token"]].emplace_back(s["timestamp"].get<int64_t>(), s["token"]);
    ++out.samples;
  }
  for (auto& [scene, list] : by_scene) {
    std::sort(list.begin(), list.end());
    for (const auto& [t, token] : list) out.tokens[scene].push_back(token);
  }
  return out;
}

double Wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

// The keyframe-protocol slice of a dataroot's v1.0-mini tables into DIR/clips.arrow.
SliceOptions KeyframeSlice(const std::string& dataroot, const std::string& dir) {
  SliceOptions o;
  o.dataroot = dataroot;
  o.version = "v1.0-mini";
  o.protocol = SliceProtocol::kKeyframe;
  o.out_path = TempDir(dir) + "/clips.arrow";
  return o;
}

TEST(KeyframeProtocol, EverySampleWithTheKeyframesItHoldsAndTheMask) {
  const std::string root = Synth("every", true);
  const SliceOptions o = KeyframeSlice(root, "every");
  SliceStats stats;
  const Status st = RunSlice(o, &stats);
  ASSERT_TRUE(st.ok()) << st.ToString();
  const Scenes scenes = ReadScenes(root + "/v1.0-mini");
  EXPECT_EQ(stats.windows, scenes.samples);  // every sample: the CAN bus gives each an ego state
  EXPECT_EQ(stats.windows_short_future, 6 * static_cast<int64_t>(scenes.tokens.size()));
  EXPECT_EQ(stats.windows_no_ego_state, 0);

  auto reader = ClipsReader::Open(o.out_path);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  ASSERT_TRUE((*reader)->has(ClipsColumn::kKeyframeValid));
  (*reader)->AcceptPartialClips();
  int64_t checked = 0;
  for (int b = 0; b < (*reader)->num_batches(); ++b) {
    auto batch = (*reader)->ReadBatch(b);
    ASSERT_TRUE(batch.ok()) << batch.status().ToString();
    for (int64_t i = 0; i < batch->num_rows; ++i) {
      const std::string token(batch->token[i]);
      const std::vector<std::string>* list = nullptr;
      int c = -1;
      for (const auto& [scene, tokens] : scenes.tokens) {
        auto it = std::find(tokens.begin(), tokens.end(), token);
        if (it != tokens.end()) list = &tokens, c = static_cast<int>(it - tokens.begin());
      }
      ASSERT_NE(list, nullptr) << token;
      const int n = static_cast<int>(list->size());
      const Pose2 cur = scenes.pose_of_sample.at(token);
      for (int j = 0; j < 16; ++j) {
        const int want = j < 4 ? c - 4 + j : c + 1 + (j - 4);
        const bool held = want >= 0 && want < n && (j < 4 || j - 4 < 6);
        EXPECT_EQ(batch->keyframe_valid->valid(i, j), held) << token << " keyframe " << j;
        // A keyframe not held repeats the nearest held one: the scene's first, or the last within 3 s.
        const int k = held ? want : j < 4 ? 0 : std::min(n - 1, c + 6);
        const Pose2 p = scenes.pose_of_sample.at((*list)[k]);
        const double dx = p.x - cur.x, dy = p.y - cur.y;
        const double ex = std::cos(cur.yaw) * dx + std::sin(cur.yaw) * dy;
        const double ey = -std::sin(cur.yaw) * dx + std::cos(cur.yaw) * dy;
        const double* wp = j < 4 ? batch->wp_past.row(i) + 3 * j : batch->wp_future.row(i) + 3 * (j - 4);
        EXPECT_NEAR(wp[0], ex, 1e-3) << token << " keyframe " << j;
        EXPECT_NEAR(wp[1], ey, 1e-3) << token << " keyframe " << j;
        EXPECT_NEAR(Wrap(wp[2] - (p.yaw - cur.yaw)), 0.0, 1e-4) << token << " keyframe " << j;
        const double time = batch->keyframe_time_s->at(i, j);
        if (held) {
          EXPECT_NEAR(time, (p.t - cur.t) * 1e-6, 1e-9) << token;
        } else {
          EXPECT_TRUE(std::isnan(time)) << token << " keyframe " << j;
        }
      }
      EXPECT_EQ(batch->keyframe_valid->PastHeld(i), std::min(4, c));
      EXPECT_EQ(batch->keyframe_valid->FutureHeld(i), std::min(6, n - 1 - c));
      // Agents only at the keyframes the clip holds.
      const AgentsView& a = *batch->agents;
      for (int64_t k = a.list.begin(i); k < a.list.end(i); ++k) EXPECT_LE(a.frame[k], std::min(6, n - 1 - c)) << token;
      ++checked;
    }
  }
  EXPECT_EQ(checked, scenes.samples);
}

TEST(KeyframeProtocol, WithoutCanBusTheFirstTwoSamplesHaveNoEgoState) {
  const std::string root = Synth("nocan", false);
  const SliceOptions o = KeyframeSlice(root, "nocan");
  SliceStats stats;
  const Status st = RunSlice(o, &stats);
  ASSERT_TRUE(st.ok()) << st.ToString();
  const Scenes scenes = ReadScenes(root + "/v1.0-mini");
  const int64_t n_scenes = static_cast<int64_t>(scenes.tokens.size());
  EXPECT_EQ(stats.windows_no_ego_state, 2 * n_scenes);
  EXPECT_EQ(stats.windows, scenes.samples - 2 * n_scenes);
  EXPECT_EQ(stats.windows_ego_pose, stats.windows);
}

TEST(KeyframeProtocol, OtherToolsRefuseAPartialClipNamingIt) {
  const std::string root = Synth("refuse", true);
  SliceOptions o = KeyframeSlice(root, "refuse");
  ASSERT_TRUE(RunSlice(o).ok());
  command::LabelerOptions lo;
  lo.clips_path = o.out_path;
  lo.out_path = TempDir("refuse") + "/commands.arrow";
  const Status st = command::RunLabeler(lo);
  ASSERT_FALSE(st.ok());
  // The shard's first row is a scene's first sample: no past keyframe.
  EXPECT_NE(st.message().find("row 0 (token "), std::string::npos) << st.ToString();
  EXPECT_NE(st.message().find("--protocol keyframe"), std::string::npos) << st.ToString();
  EXPECT_NE(st.message().find("0 of the 4 past"), std::string::npos) << st.ToString();
  EXPECT_FALSE(std::filesystem::exists(lo.out_path));

  // The default protocol writes no mask column: its shards are as before.
  o.protocol = SliceProtocol::kWindow;
  o.out_path = TempDir("refuse") + "/windows.arrow";
  ASSERT_TRUE(RunSlice(o).ok());
  auto reader = ClipsReader::Open(o.out_path);
  ASSERT_TRUE(reader.ok());
  EXPECT_FALSE((*reader)->has(ClipsColumn::kKeyframeValid));
}

// The numbers of a released record's "(x, y, yaw) (x, y, yaw) ..." field, in order.
std::vector<double> RecordNumbers(const std::string& field) {
  std::vector<double> out;
  const std::regex number(R"(-?[0-9]+(\.[0-9]+)?)");
  for (auto it = std::sregex_iterator(field.begin(), field.end(), number); it != std::sregex_iterator(); ++it) {
    out.push_back(std::stod(it->str()));
  }
  return out;
}

// scene-0916 (a val scene, the one whose ego poses the test data holds; no CAN bus): every sample
// but its first two. Each keyframe a sample holds is the paper's released record's of that sample
// (2 decimals), and the window protocol's clip's bit for bit.
TEST(KeyframeProtocol, RealScene0916AgreesWithTheReleasedRecordsAndTheWindows) {
  const std::string root = "../shared/data/nuscenes-scene-0916";
  const std::string records = "../shared/data/navidrive-reasons/nuscenes_reasons_mini_val_Qwen_8B.jsonl";
  if (!std::filesystem::exists(root + "/v1.0-mini/sample.json") || !std::filesystem::exists(records)) {
    GTEST_SKIP() << root << " or " << records << " absent";
  }
  const Scenes scenes = ReadScenes(root + "/v1.0-mini");
  ASSERT_EQ(scenes.tokens.size(), 1u);
  SliceOptions o = KeyframeSlice(root, "scene0916");
  o.scenes = {"scene-0916"};
  SliceStats stats;
  const Status st = RunSlice(o, &stats);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(stats.windows, scenes.samples - 2);
  EXPECT_EQ(stats.windows_no_ego_state, 2);
  EXPECT_EQ(stats.windows_short_future, 6);
  SliceOptions w = o;
  w.protocol = SliceProtocol::kWindow;
  w.out_path = TempDir("scene0916") + "/windows.arrow";
  ASSERT_TRUE(RunSlice(w).ok());

  std::map<std::string, std::vector<double>> window_values;
  auto windows = ClipsReader::Open(w.out_path).value();
  ClipsBatch wb = windows->ReadBatch(0).value();
  ASSERT_EQ(windows->num_batches(), 1);
  for (int64_t i = 0; i < wb.num_rows; ++i) {
    std::vector<double>& v = window_values[std::string(wb.token[i])];
    v.assign(wb.wp_past.row(i), wb.wp_past.row(i) + kPastWidth);
    v.insert(v.end(), wb.wp_future.row(i), wb.wp_future.row(i) + kFutureWidth);
  }
  ASSERT_EQ(window_values.size(), static_cast<size_t>(scenes.samples - 16));
  auto samples = ClipsReader::Open(o.out_path).value();
  samples->AcceptPartialClips();
  ClipsBatch sb = samples->ReadBatch(0).value();
  ASSERT_EQ(samples->num_batches(), 1);
  std::map<std::string, std::vector<double>> released;  // past then future, as in the clips
  for (const auto& r : navidrive::testing::ReadJsonl(records)) {
    std::vector<double> v = RecordNumbers(r["wp_past"].get<std::string>());
    const std::vector<double> future = RecordNumbers(r["wp_future"].get<std::string>());
    v.insert(v.end(), future.begin(), future.end());
    released[r["token"][0].get<std::string>()] = v;
  }
  int64_t against_records = 0;
  for (int64_t i = 0; i < sb.num_rows; ++i) {
    auto it = released.find(std::string(sb.token[i]));
    if (it == released.end()) continue;
    ASSERT_EQ(it->second.size(), static_cast<size_t>(kPastWidth + kFutureWidth)) << sb.token[i];
    for (int j = 0; j < kKeyframeTimeWidth; ++j) {
      if (!sb.keyframe_valid->valid(i, j)) continue;
      const double* v = j < kNumPast ? sb.wp_past.row(i) + 3 * j : sb.wp_future.row(i) + 3 * (j - kNumPast);
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(v[k], it->second[3 * j + k], 0.005 + 1e-9) << sb.token[i] << " " << j;
    }
    ++against_records;
  }
  EXPECT_EQ(against_records, 25);  // the released mini_val records of scene-0916
  int64_t compared = 0;
  for (int64_t i = 0; i < sb.num_rows; ++i) {
    auto it = window_values.find(std::string(sb.token[i]));
    if (it == window_values.end()) continue;
    for (int j = 0; j < kKeyframeTimeWidth; ++j) {
      const bool in_window = j < kNumPast || j - kNumPast < kKeyframeHorizon;
      EXPECT_EQ(sb.keyframe_valid->valid(i, j), in_window) << sb.token[i] << " keyframe " << j;
      if (!in_window) continue;
      const double* v = j < kNumPast ? sb.wp_past.row(i) + 3 * j : sb.wp_future.row(i) + 3 * (j - kNumPast);
      for (int k = 0; k < 3; ++k) EXPECT_EQ(v[k], it->second[3 * j + k]) << sb.token[i] << " keyframe " << j;
    }
    ++compared;
  }
  EXPECT_EQ(compared, scenes.samples - 16);
}

}  // namespace
}  // namespace navidrive::clip
