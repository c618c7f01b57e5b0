// nusc-synth writes a dataroot that is valid by the nuScenes schema's own rules (checked here with
// an independent JSON reader), is reproducible by seed, and slices into the expected clips.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "clip/slicer.h"
#include "shard/reader.h"
#include "synth/synth.h"
#include "util/hash.h"

namespace navidrive::synth {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string Dir() {
  const auto dir = fs::temp_directory_path() / ("navidrive_synth_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir.string();
}

json Table(const std::string& root, const std::string& name) {
  std::ifstream in(root + "/v1.0-mini/" + name + ".json");
  return json::parse(in);
}

std::string Make(const std::string& name, uint64_t seed, int scenes, bool images) {
  SynthOptions o;
  o.out_dir = Dir() + "/" + name;
  o.seed = seed;
  o.num_scenes = scenes;
  o.images = images ? 1 : 0;
  o.overwrite = true;
  SynthStats stats;
  EXPECT_TRUE(RunSynth(o, &stats).ok());
  EXPECT_EQ(stats.scenes, scenes);
  return o.out_dir;
}

// Hash of every file under a directory, by relative path.
std::map<std::string, std::string> Hashes(const std::string& root) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (e.is_regular_file()) out[fs::relative(e.path(), root).string()] = HashFile(e.path().string()).value();
  }
  return out;
}

TEST(Synth, TablesAreCompleteAndEveryReferenceResolves) {
  const std::string root = Make("valid", 3, 3, true);
  std::map<std::string, std::set<std::string>> tokens;
  for (const char* t : {"attribute", "calibrated_sensor", "category", "ego_pose", "instance", "log", "map", "sample",
                        "sample_annotation", "sample_data", "scene", "sensor", "visibility"}) {
    const json rows = Table(root, t);
    ASSERT_TRUE(rows.is_array()) << t;
    ASSERT_FALSE(rows.empty()) << t;
    for (const auto& r : rows) EXPECT_TRUE(tokens[t].insert(r.at("token").get<std::string>()).second) << t << " duplicate";
  }
  auto expect_in = [&](const std::string& table, const std::string& token) {
    EXPECT_TRUE(tokens[table].count(token)) << table << " has no token " << token;
  };
  for (const auto& s : Table(root, "scene")) {
    expect_in("log", s["log_token"]);
    expect_in("sample", s["first_sample_token"]);
  }
  // Samples of a scene form a doubly linked list in time order with nbr_samples entries.
  const json samples = Table(root, "sample");
  std::map<std::string, json> by_token;
  for (const auto& s : samples) by_token[s["token"]] = s;
  for (const auto& scene : Table(root, "scene")) {
    int n = 0;
    int64_t last_ts = 0;
    for (std::string t = scene["first_sample_token"]; !t.empty(); t = by_token.at(t)["next"].get<std::string>()) {
      EXPECT_GT(by_token.at(t)["timestamp"].get<int64_t>(), last_ts);
      last_ts = by_token.at(t)["timestamp"].get<int64_t>();
      ++n;
    }
    EXPECT_EQ(n, scene["nbr_samples"].get<int>());
  }
  int keyframes = 0;
  for (const auto& sd : Table(root, "sample_data")) {
    expect_in("sample", sd["sample_token"]);
    expect_in("ego_pose", sd["ego_pose_token"]);
    expect_in("calibrated_sensor", sd["calibrated_sensor_token"]);
    if (sd["is_key_frame"].get<bool>()) {
      ++keyframes;
      if (sd["fileformat"] == "jpg") {
        EXPECT_TRUE(fs::exists(root + "/" + sd["filename"].get<std::string>()));
      }
    }
  }
  EXPECT_EQ(keyframes, 3 * 40 * 12);  // every sample has all 12 sensors
  for (const auto& a : Table(root, "sample_annotation")) {
    expect_in("sample", a["sample_token"]);
    expect_in("instance", a["instance_token"]);
    expect_in("visibility", a["visibility_token"]);
    const auto& q = a["rotation"];
    const double norm = std::hypot(std::hypot(q[0].get<double>(), q[1].get<double>()), std::hypot(q[2].get<double>(), q[3].get<double>()));
    EXPECT_NEAR(norm, 1.0, 1e-9);
  }
  for (const auto& c : Table(root, "calibrated_sensor")) expect_in("sensor", c["sensor_token"]);
  for (const char* scene : {"scene-0061", "scene-0103", "scene-0553"}) {
    const json pose = json::parse(std::ifstream(root + "/can_bus/" + scene + "_pose.json"));
    EXPECT_GT(pose.size(), 40u * 25u) << scene << ": 50 Hz over 20 s";
  }
}

TEST(Synth, SameSeedSameBytesOtherSeedOtherData) {
  const auto a = Hashes(Make("a", 9, 2, true));
  const auto b = Hashes(Make("b", 9, 2, true));
  const auto c = Hashes(Make("c", 10, 2, true));
  EXPECT_EQ(a, b);
  EXPECT_NE(a.at("v1.0-mini/ego_pose.json"), c.at("v1.0-mini/ego_pose.json"));
}

// The CAN bus speed at a keyframe agrees with how far the ego poses move around it.
TEST(Synth, CanBusSpeedMatchesEgoPoseMotion) {
  const std::string root = Make("can", 4, 1, false);
  const json pose = json::parse(std::ifstream(root + "/can_bus/scene-0061_pose.json"));
  for (size_t i = 100; i + 50 < pose.size(); i += 50) {
    const auto& a = pose[i - 25];
    const auto& b = pose[i + 25];
    const double dist = std::hypot(b["pos"][0].get<double>() - a["pos"][0].get<double>(),
                                   b["pos"][1].get<double>() - a["pos"][1].get<double>());
    const double dt = (b["utime"].get<int64_t>() - a["utime"].get<int64_t>()) * 1e-6;
    EXPECT_NEAR(dist / dt, pose[i]["vel"][0].get<double>(), 0.15) << "message " << i;
  }
}

TEST(Synth, SlicesIntoTwentyFourClipsPerScene) {
  const std::string root = Make("slice", 1, 10, false);
  clip::SliceOptions o;
  o.dataroot = root;
  o.version = "v1.0-mini";
  o.split = "mini_train";
  o.out_path = Dir() + "/clips.arrow";
  o.ego_state = clip::EgoStateMode::kCanBus;
  clip::SliceStats stats;
  ASSERT_TRUE(clip::RunSlice(o, &stats).ok());
  EXPECT_EQ(stats.windows, 8 * (40 - 16));
  EXPECT_EQ(stats.windows_can_bus, stats.windows);
  EXPECT_GT(stats.agents, 0);
  auto reader = shard::ShardReader::Open(o.out_path).value();
  EXPECT_EQ(reader->num_rows(), 8 * 24);
}

// `--preset trainval` stands in for the real v1.0-trainval in benchmarks, so its tables must be as
// large per scene as the real ones: 850 scenes with 34,149 samples, 2,631,083 sample_data rows,
// 1,166,187 annotations and 64,386 instances (the devkit's table counts). Three cycles of the 7
// scenario kinds, counted with an independent JSON reader, within 15 % of the real per-scene sizes.
TEST(Synth, TrainvalPresetMatchesRealTableSizesPerScene) {
  SynthOptions o;
  o.out_dir = Dir() + "/trainval";
  o.preset = "trainval";
  o.num_scenes = 21;
  o.overwrite = true;
  ASSERT_TRUE(RunSynth(o, nullptr).ok());
  auto rows = [&](const char* table) {
    std::ifstream in(o.out_dir + "/v1.0-trainval/" + table + ".json");
    return static_cast<double>(json::parse(in).size()) / o.num_scenes;
  };
  const std::map<std::string, double> real_per_scene = {{"sample", 34149.0 / 850},
                                                        {"sample_data", 2631083.0 / 850},
                                                        {"sample_annotation", 1166187.0 / 850},
                                                        {"instance", 64386.0 / 850}};
  for (const auto& [table, real] : real_per_scene) {
    const double ours = rows(table.c_str());
    EXPECT_NEAR(ours / real, 1.0, 0.15) << table << ": " << ours << " rows per scene, real " << real;
  }
}

}  // namespace
}  // namespace navidrive::synth
