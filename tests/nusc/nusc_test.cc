#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include <nlohmann/json.hpp>

#include "common/json_files.h"

#include "release/navidrive_jsonl.h"
#include "nusc/can_bus.h"
#include "nusc/geometry.h"
#include "nusc/splits.h"
#include "nusc/tables.h"

namespace navidrive::nusc {
namespace {

using navidrive::testing::ReadJson;
using navidrive::testing::ReadJsonl;

const std::string kData = "../shared/data";

std::string TempDir(const std::string& name) {
  auto dir = std::filesystem::temp_directory_path() / ("navidrive_nusc_test_" + std::to_string(::getpid())) / name;
  std::filesystem::create_directories(dir);
  return dir.string();
}

void WriteFile(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

TEST(Splits, MatchOfficialListsFile) {
  const std::string path = kData + "/nuscenes-splits.json";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " absent";
  const auto j = ReadJson(path);
  for (const char* split : {"train", "val"}) {
    std::vector<std::string> expected;
    for (const auto& [loc, parts] : j["scenes"].items())
      if (parts.contains(split))
        for (const auto& s : parts[split]) expected.push_back(s["scene_name"]);
    std::sort(expected.begin(), expected.end());
    auto got = SplitScenes(split);
    ASSERT_TRUE(got.ok());
    EXPECT_EQ(*got, expected) << split;
  }
  EXPECT_EQ(SplitScenes("train")->size(), 700u);
  EXPECT_EQ(SplitScenes("val")->size(), 150u);
}

TEST(Splits, MiniAndBlacklist) {
  EXPECT_EQ(*SplitScenes("mini_val"), (std::vector<std::string>{"scene-0103", "scene-0916"}));
  EXPECT_EQ(SplitScenes("mini_train")->size(), 8u);
  EXPECT_FALSE(SplitScenes("test").ok());
  int n = 0;
  for (int i = 1; i <= 1200; ++i) n += IsCanBlacklisted(SceneName(i));
  EXPECT_EQ(n, 8 + 7 + 6 + 1);
  EXPECT_TRUE(IsCanBlacklisted("scene-0419"));
  EXPECT_FALSE(IsCanBlacklisted("scene-0169"));
  EXPECT_EQ(SceneNumber("scene-0103"), 103);
  EXPECT_EQ(SceneNumber("scene-x"), -1);
}

TEST(Geometry, RelativePoseByHand) {
  // Frame at (10, 5) facing +y (yaw 90 deg); a point 2 m ahead of it is at (10, 7).
  const double h = std::sqrt(0.5);
  Pose frame{{10, 5, 0}, {h, 0, 0, h}};
  Pose child{{10, 7, 0}, {1, 0, 0, 0}};  // facing +x: 90 deg to the right of the frame
  const auto r = Relative(frame, child);
  EXPECT_NEAR(r.x, 2, 1e-12);
  EXPECT_NEAR(r.y, 0, 1e-12);
  EXPECT_NEAR(r.yaw, -M_PI / 2, 1e-12);
  EXPECT_NEAR(WrapAngle(3 * M_PI / 2), -M_PI / 2, 1e-12);
}

// The released records' vel_val, acc_val, yr_val for scene-0103 come from the CAN pose message
// nearest to each current keyframe (sample timestamps stand in for the missing ego_pose table).
TEST(CanBus, Scene0103MatchesReleasedRecords) {
  const std::string meta = kData + "/nuscenes-mini-meta";
  const std::string records = kData + "/navidrive-reasons/nuscenes_reasons_mini_val_Qwen_8B.jsonl";
  if (!std::filesystem::exists(meta) || !std::filesystem::exists(records)) GTEST_SKIP() << "real data absent";
  std::string scene_token;
  for (const auto& s : ReadJson(meta + "/v1.0-mini/scene.json"))
    if (s["name"] == "scene-0103") scene_token = s["token"];
  ASSERT_FALSE(scene_token.empty());
  std::vector<std::pair<int64_t, std::string>> keyframes;
  for (const auto& s : ReadJson(meta + "/v1.0-mini/sample.json"))
    if (s["scene_token"] == scene_token) keyframes.emplace_back(s["timestamp"].get<int64_t>(), s["token"]);
  std::sort(keyframes.begin(), keyframes.end());
  std::map<std::string, int64_t> current;  // windows: current keyframe 4 .. n - 13
  for (size_t c = 4; c + 12 < keyframes.size(); ++c) current[keyframes[c].second] = keyframes[c].first;

  auto can = LoadCanPoses(meta, "scene-0103");
  ASSERT_TRUE(can.ok()) << can.status().ToString();
  EXPECT_EQ(can->size(), 969u);
  int matched = 0;
  std::ifstream in(records);
  for (std::string line; std::getline(in, line);) {
    const auto r = nlohmann::json::parse(line);
    auto it = current.find(r["token"][0].get<std::string>());
    if (it == current.end()) continue;
    const int64_t m = NearestMessage(*can, it->second);
    ASSERT_GE(m, 0);
    EXPECT_LE(std::llabs((*can)[m].utime - it->second), 20000);
    const EgoState e = EgoStateFromCan((*can)[m]);
    auto num = [](double v) { return std::stod(release::FormatRounded(v)); };
    SCOPED_TRACE(it->first);
    EXPECT_EQ(num(e.speed_mps), r["vel_val"].get<double>());
    EXPECT_EQ(num(e.accel_mps2[0]), r["acc_val"][0].get<double>());
    EXPECT_EQ(num(e.accel_mps2[1]), r["acc_val"][1].get<double>());
    EXPECT_EQ(num(e.yaw_rate_rps), r["yr_val"].get<double>());
    ++matched;
  }
  EXPECT_EQ(matched, 24);
  EXPECT_EQ(current.size(), 24u);
}

TEST(CanBus, NearestTiesGoEarlier) {
  std::vector<CanPose> m(3);
  m[0].utime = 100, m[1].utime = 200, m[2].utime = 300;
  EXPECT_EQ(NearestMessage(m, 150), 0);
  EXPECT_EQ(NearestMessage(m, 151), 1);
  EXPECT_EQ(NearestMessage(m, 10), 0);
  EXPECT_EQ(NearestMessage(m, 1000), 2);
  EXPECT_EQ(NearestMessage({}, 5), -1);
}

// A minimal dataroot written by hand, for the bad-input cases.
struct TinyRoot {
  std::string root;
  std::map<std::string, std::string> tables;
  explicit TinyRoot(const std::string& name) : root(TempDir(name)) {
    tables["scene"] = R"([{"token": "sc", "log_token": "", "nbr_samples": 2, "first_sample_token": "s0", "last_sample_token": "s1", "name": "scene-0001", "description": ""}])";
    tables["sample"] = R"([{"token": "s0", "timestamp": 1000, "prev": "", "next": "s1", "scene_token": "sc"}, {"token": "s1", "timestamp": 2000, "prev": "s0", "next": "", "scene_token": "sc"}])";
    tables["sample_data"] = R"([{"token": "d0", "sample_token": "s0", "ego_pose_token": "e0", "calibrated_sensor_token": "c0", "timestamp": 1000, "is_key_frame": true, "filename": "a"}, {"token": "d1", "sample_token": "s1", "ego_pose_token": "e1", "calibrated_sensor_token": "c0", "timestamp": 2000, "is_key_frame": true, "filename": "b"}])";
    tables["ego_pose"] = R"([{"token": "e0", "timestamp": 1000, "rotation": [1, 0, 0, 0], "translation": [0, 0, 0]}, {"token": "e1", "timestamp": 2000, "rotation": [1, 0, 0, 0], "translation": [1, 0, 0]}])";
    tables["calibrated_sensor"] = R"([{"token": "c0", "sensor_token": "l", "translation": [0, 0, 0], "rotation": [1, 0, 0, 0], "camera_intrinsic": []}])";
    tables["sensor"] = R"([{"token": "l", "channel": "LIDAR_TOP", "modality": "lidar"}])";
  }
  Result<std::unique_ptr<Database>> Load() {
    std::filesystem::create_directories(root + "/v1.0-mini");
    for (const auto& entry : std::filesystem::directory_iterator(root + "/v1.0-mini")) std::filesystem::remove(entry);
    for (const auto& [t, text] : tables) WriteFile(root + "/v1.0-mini/" + t + ".json", text);
    return Database::Load(root, "v1.0-mini");
  }
};

TEST(Tables, TinyRootLoads) {
  TinyRoot t("ok");
  auto db = t.Load();
  ASSERT_TRUE(db.ok()) << db.status().ToString();
  EXPECT_EQ((*db)->scene_samples[0].size(), 2u);
  EXPECT_FALSE((*db)->has_annotations());
}

TEST(Tables, BadInputNamesFileAndToken) {
  {
    TinyRoot t("missing");
    t.tables.erase("ego_pose");
    auto db = t.Load();
    ASSERT_FALSE(db.ok());
    EXPECT_NE(db.status().message().find("ego_pose.json"), std::string::npos) << db.status().ToString();
  }
  {
    TinyRoot t("malformed");
    t.tables["sample"] = R"([{"token": "s0", "timestamp": 1000,)";
    auto db = t.Load();
    ASSERT_FALSE(db.ok());
    EXPECT_NE(db.status().message().find("sample.json"), std::string::npos) << db.status().ToString();
  }
  {
    TinyRoot t("dangling");
    t.tables["sample_data"] = R"([{"token": "d0", "sample_token": "s0", "ego_pose_token": "nope", "calibrated_sensor_token": "c0", "timestamp": 1000, "is_key_frame": true, "filename": "a"}])";
    auto db = t.Load();
    ASSERT_FALSE(db.ok());
    EXPECT_NE(db.status().message().find("nope"), std::string::npos) << db.status().ToString();
    EXPECT_NE(db.status().message().find("d0"), std::string::npos) << db.status().ToString();
  }
  {
    TinyRoot t("nonmonotonic");
    t.tables["sample"] = R"([{"token": "s0", "timestamp": 3000, "prev": "", "next": "s1", "scene_token": "sc"}, {"token": "s1", "timestamp": 2000, "prev": "s0", "next": "", "scene_token": "sc"}])";
    auto db = t.Load();
    ASSERT_FALSE(db.ok());
    EXPECT_NE(db.status().message().find("monotonic"), std::string::npos) << db.status().ToString();
    EXPECT_NE(db.status().message().find("s1"), std::string::npos);
  }
  {
    TinyRoot t("wrongtype");
    t.tables["ego_pose"] = R"([{"token": "e0", "timestamp": "x", "rotation": [1, 0, 0, 0], "translation": [0, 0, 0]}])";
    auto db = t.Load();
    ASSERT_FALSE(db.ok());
    EXPECT_NE(db.status().message().find("timestamp"), std::string::npos) << db.status().ToString();
  }
}

TEST(Tables, Scene0916Loads) {
  const std::string root = kData + "/nuscenes-scene-0916";
  if (!std::filesystem::exists(root)) GTEST_SKIP() << root << " absent";
  auto db = Database::Load(root, "v1.0-mini");
  ASSERT_TRUE(db.ok()) << db.status().ToString();
  EXPECT_EQ((*db)->samples.size(), 41u);
  EXPECT_EQ((*db)->annotations.size(), 2424u);
  for (const auto& slots : (*db)->sample_slots) EXPECT_GE(slots[kLidarSlot], 0);
}

}  // namespace
}  // namespace navidrive::nusc
