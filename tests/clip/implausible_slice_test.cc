// nusc-slice leaves out the windows whose CAN ego state or pose steps are not a car's (a corrupt
// message, a pose that teleports), counting them and naming the first: edited into a nusc-synth
// dataroot by hand, the rest of the scene unchanged.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "clip/slicer.h"
#include "synth/synth.h"

namespace navidrive::clip {
namespace {

namespace fs = std::filesystem;

// Two scenes of 20 keyframes: 4 windows each.
std::string Dataroot(const std::string& name) {
  synth::SynthOptions so;
  so.out_dir = (fs::temp_directory_path() / ("navidrive_implausible_" + std::to_string(::getpid())) / name).string();
  fs::create_directories(fs::path(so.out_dir).parent_path());
  so.num_scenes = 2;
  so.samples_per_scene = 20;
  so.images = 0;
  so.overwrite = true;
  EXPECT_TRUE(synth::RunSynth(so).ok());
  return so.out_dir;
}

SliceStats Slice(const std::string& root) {
  SliceOptions o;
  o.dataroot = root;
  o.version = "v1.0-mini";
  o.out_path = root + "/clips.arrow";
  SliceStats stats;
  const Status st = RunSlice(o, &stats);
  EXPECT_TRUE(st.ok()) << st.ToString();
  return stats;
}

TEST(Slice, ImplausibleCanSpeedsAndPoseTeleportsAreLeftOutAndNamed) {
  EXPECT_EQ(Slice(Dataroot("clean")).windows, 8);

  // Every CAN speed of the first scene 1e300 m/s: none of its windows is a car's.
  const std::string can = Dataroot("can");
  const std::string pose_file = can + "/can_bus/scene-0061_pose.json";
  nlohmann::json pose = nlohmann::json::parse(std::ifstream(pose_file));
  for (auto& m : pose) m["vel"][0] = 1e300;
  std::ofstream(pose_file) << pose.dump();
  SliceStats s = Slice(can);
  EXPECT_EQ(s.windows, 4);
  EXPECT_EQ(s.windows_implausible, 4);
  ASSERT_FALSE(s.implausible_examples.empty());
  EXPECT_NE(s.implausible_examples[0].find("speed"), std::string::npos) << s.implausible_examples[0];

  // The ego pose of keyframe 10 moved 500 m: the windows whose 16 keyframes hold it are left out.
  const std::string tele = Dataroot("teleport");
  const std::string ego_file = tele + "/v1.0-mini/ego_pose.json";
  nlohmann::json samples = nlohmann::json::parse(std::ifstream(tele + "/v1.0-mini/sample.json"));
  nlohmann::json data = nlohmann::json::parse(std::ifstream(tele + "/v1.0-mini/sample_data.json"));
  nlohmann::json ego = nlohmann::json::parse(std::ifstream(ego_file));
  std::string key_sample;
  for (const auto& smp : samples) {
    if (smp["prev"] == "") key_sample = smp["token"];
  }
  for (int k = 0; k < 10; ++k) {
    for (const auto& smp : samples) {
      if (smp["token"] == key_sample) {
        key_sample = smp["next"];
        break;
      }
    }
  }
  std::string pose_token;
  for (const auto& sd : data) {
    if (sd["sample_token"] == key_sample && sd["is_key_frame"].get<bool>() &&
        sd["filename"].get<std::string>().find("LIDAR_TOP") != std::string::npos) {
      pose_token = sd["ego_pose_token"];
    }
  }
  ASSERT_FALSE(pose_token.empty());
  for (auto& p : ego) {
    if (p["token"] == pose_token) p["translation"][0] = p["translation"][0].get<double>() + 500.0;
  }
  std::ofstream(ego_file) << ego.dump();
  s = Slice(tele);
  EXPECT_GT(s.windows_implausible, 0);
  EXPECT_EQ(s.windows + s.windows_implausible, 8);
  ASSERT_FALSE(s.implausible_examples.empty());
  EXPECT_NE(s.implausible_examples[0].find("step"), std::string::npos) << s.implausible_examples[0];
}

}  // namespace
}  // namespace navidrive::clip
