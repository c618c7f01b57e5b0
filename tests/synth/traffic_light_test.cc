// nusc-synth --traffic-lights: the signal scenes' tables, their traffic_lights.csv and the ego's
// motion agree (read back with an independent JSON reader), a red light is green until a second
// before the braking, and the other scenes are unchanged.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "synth/synth.h"
#include "util/hash.h"

namespace navidrive::synth {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string Make(const std::string& name, int scenes, double lights) {
  SynthOptions o;
  o.out_dir = (fs::temp_directory_path() / ("navidrive_tl_" + std::to_string(::getpid())) / name).string();
  fs::create_directories(fs::path(o.out_dir).parent_path());
  o.num_scenes = scenes;
  o.images = 0;
  o.traffic_lights = lights;
  o.overwrite = true;
  EXPECT_TRUE(RunSynth(o).ok());
  return o.out_dir;
}

json Table(const std::string& root, const std::string& name) {
  return json::parse(std::ifstream(root + "/v1.0-mini/" + name + ".json"));
}

struct LightRow {
  std::string sample, scene, light;
  double distance_m, speed_mps;
  bool braking, turns_red;
};

std::vector<LightRow> ReadCsv(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "sample_token,scene,light,distance_m,speed_mps,braking,turns_red");
  std::vector<LightRow> rows;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    LightRow r;
    std::string d, v, b, t;
    std::getline(ss, r.sample, ','), std::getline(ss, r.scene, ','), std::getline(ss, r.light, ',');
    std::getline(ss, d, ','), std::getline(ss, v, ','), std::getline(ss, b, ','), std::getline(ss, t, ',');
    r.distance_m = std::stod(d), r.speed_mps = std::stod(v), r.braking = b == "1", r.turns_red = t == "1";
    rows.push_back(r);
  }
  return rows;
}

TEST(TrafficLights, TheCsvTheAnnotationsAndTheMotionAgree) {
  const std::string root = Make("all", 8, 1.0);
  std::map<std::string, std::string> category_name;
  for (const auto& c : Table(root, "category")) category_name[c["token"]] = c["name"];
  std::map<std::string, std::string> instance_category;
  for (const auto& i : Table(root, "instance")) instance_category[i["token"]] = category_name.at(i["category_token"]);
  std::map<std::string, json> light_at_sample;  // sample token -> the light's annotation
  for (const auto& a : Table(root, "sample_annotation")) {
    const std::string& cat = instance_category.at(a["instance_token"]);
    if (cat.rfind("static_object.traffic_light.", 0) == 0) {
      EXPECT_TRUE(light_at_sample.emplace(a["sample_token"], a).second) << "two lights at one sample";
      EXPECT_EQ(a["visibility_token"], "4");
    }
  }
  std::map<std::string, json> ego_at_sample;  // via the LIDAR_TOP keyframe's ego pose
  std::map<std::string, json> pose_by_token;
  for (const auto& p : Table(root, "ego_pose")) pose_by_token[p["token"]] = p;
  for (const auto& sd : Table(root, "sample_data")) {
    if (sd["is_key_frame"].get<bool>() && sd["filename"].get<std::string>().find("LIDAR_TOP") != std::string::npos) {
      ego_at_sample[sd["sample_token"]] = pose_by_token.at(sd["ego_pose_token"]);
    }
  }
  const std::vector<LightRow> rows = ReadCsv(root + "/traffic_lights.csv");
  ASSERT_EQ(rows.size(), 8u * 40u);
  std::map<std::string, std::vector<LightRow>> by_scene;
  for (const LightRow& r : rows) by_scene[r.scene].push_back(r);
  int red = 0, green = 0, turned = 0;  // turned: red scenes whose keyframes see both colours
  for (const auto& [scene, keyframes] : by_scene) {
    const bool is_red = keyframes[0].turns_red;
    (is_red ? red : green) += 1;
    for (size_t k = 0; k < keyframes.size(); ++k) {
      const LightRow& r = keyframes[k];
      EXPECT_EQ(r.turns_red, is_red) << scene;
      if (!is_red) {
        EXPECT_EQ(r.light, "green") << scene;
      }
      if (k > 0) {
        EXPECT_LE(r.distance_m, keyframes[k - 1].distance_m + 1e-9) << scene << " the light moves away";
        // Green, then red for good; the braking starts a second after it turns (two keyframes).
        if (keyframes[k - 1].light == "red") {
          EXPECT_EQ(r.light, "red") << scene;
        }
        if (keyframes[k - 1].light == "green" && r.light == "red") ++turned;
        if (r.braking && !keyframes[k - 1].braking && k >= 2) {
          EXPECT_EQ(keyframes[k - 1].light, "red") << scene << " keyframe " << k;
          EXPECT_EQ(keyframes[k - 2].light, "red") << scene << " keyframe " << k;
          if (k >= 3) {
            EXPECT_EQ(keyframes[k - 3].light, "green") << scene << " keyframe " << k;
          }
        }
      }
      if (r.braking) {
        EXPECT_EQ(r.light, "red") << scene;
      }
      if (!is_red) {
        EXPECT_GT(r.speed_mps, 4.0) << scene << ": a green light never stops the ego";
      }
      if (!is_red) {
        EXPECT_FALSE(r.braking);
      }
      // Stopped at red: the stop line is 2-4 m before the light.
      if (is_red && r.speed_mps < 0.05) {
        EXPECT_TRUE(r.braking && r.distance_m >= 2 && r.distance_m <= 4.05) << scene << " " << r.distance_m;
      }
      // Annotated within 80 m, its straight-line distance a little under the one along the path.
      const auto it = light_at_sample.find(r.sample);
      if (r.distance_m > 0 && r.distance_m < 75) {
        ASSERT_NE(it, light_at_sample.end()) << scene << " keyframe " << k << " has no light annotation";
        EXPECT_EQ(instance_category.at(it->second["instance_token"]), "static_object.traffic_light." + r.light);
        const json& ego = ego_at_sample.at(r.sample)["translation"];
        const json& box = it->second["translation"];
        const double d = std::hypot(box[0].get<double>() - ego[0].get<double>(), box[1].get<double>() - ego[1].get<double>());
        EXPECT_NEAR(d, std::hypot(r.distance_m, 4.5), 0.03 * r.distance_m + 0.2) << scene << " keyframe " << k;
      }
    }
    // A red light's braking, once begun, only slows the ego.
    for (size_t k = 1; k < keyframes.size(); ++k) {
      if (keyframes[k - 1].braking) {
        EXPECT_LE(keyframes[k].speed_mps, keyframes[k - 1].speed_mps + 0.01) << scene;
      }
    }
  }
  EXPECT_GT(red, 0);
  EXPECT_GT(turned, 0);
  EXPECT_GT(green, 0);
}

// Drawn apart from the scenes' own random streams: a scene that is not a signal scene is the same
// bytes as without the flag, and without the flag nothing is added.
TEST(TrafficLights, OtherScenesAreUnchanged) {
  const std::string plain = Make("plain", 12, 0.0);
  const std::string half = Make("half", 12, 0.5);
  EXPECT_FALSE(fs::exists(plain + "/traffic_lights.csv"));
  std::map<std::string, bool> signal_scene;
  for (const LightRow& r : ReadCsv(half + "/traffic_lights.csv")) signal_scene[r.scene] = true;
  EXPECT_GT(signal_scene.size(), 0u);
  EXPECT_LT(signal_scene.size(), 12u);
  EXPECT_EQ(Table(plain, "category").size() + 2, Table(half, "category").size());
  for (const auto& s : Table(plain, "scene")) {
    const std::string name = s["name"];
    const std::string file = "/can_bus/" + name + "_pose.json";
    if (signal_scene.count(name)) {
      EXPECT_NE(HashFile(plain + file).value(), HashFile(half + file).value()) << name;
    } else {
      EXPECT_EQ(HashFile(plain + file).value(), HashFile(half + file).value()) << name;
    }
  }
}

}  // namespace
}  // namespace navidrive::synth
