// The paper's 195 released mini_train records (../shared/data/navidrive-reasons): the
// constant-velocity baseline (speed = vel_val along x) gives L2 at 1/2/3/6 s of
// 0.302 / 0.903 / 1.805 / 5.954 m at-time, computed independently (numpy over the same records).
#include <filesystem>
#include <fstream>
#include <regex>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "eval/report.h"
#include "test_clips.h"
#include "util/file.h"

namespace navidrive::eval {
namespace {

using nlohmann::json;

constexpr char kRecords[] = "../shared/data/navidrive-reasons/nuscenes_reasons_mini_Qwen_8B.jsonl";

// "(x, y, yaw), ..." -> x, y pairs.
std::vector<double> ParseTriples(const std::string& s) {
  static const std::regex re(R"(\(\s*([-0-9.eE+]+)\s*,\s*([-0-9.eE+]+)\s*,\s*([-0-9.eE+]+)\s*\))");
  std::vector<double> xy;
  for (auto it = std::sregex_iterator(s.begin(), s.end(), re); it != std::sregex_iterator(); ++it) {
    xy.push_back(std::stod((*it)[1]));
    xy.push_back(std::stod((*it)[2]));
  }
  return xy;
}

TEST(RealData, ConstantVelocityOnReleasedMiniTrainRecords) {
  if (!std::filesystem::exists(kRecords)) GTEST_SKIP() << kRecords << " is absent (no ../shared/data here)";
  std::ifstream in(kRecords);
  std::vector<testing::TestClip> clips;
  std::string line;
  while (std::getline(in, line)) {
    const json j = json::parse(line);
    testing::TestClip c;
    c.token = j["token"][0].get<std::string>();
    c.scene = "mini_train";
    const std::vector<double> xy = ParseTriples(j["wp_future"].get<std::string>());
    ASSERT_EQ(xy.size(), 24u) << c.token;
    std::copy(xy.begin(), xy.end(), c.gt.begin());
    c.speed = j["vel_val"].get<double>();
    c.accel_x = j["acc_val"][0].get<double>();
    c.accel_y = j["acc_val"][1].get<double>();
    c.yaw_rate = j["yr_val"].get<double>();
    clips.push_back(c);
  }
  ASSERT_EQ(clips.size(), 195u);
  const std::string dir = testing::TempDir("eval_real_data");
  ASSERT_TRUE(testing::WriteTestClips(dir + "/clips.arrow", clips, /*agents=*/false).ok());
  EvalOptions o;
  o.clips_path = dir + "/clips.arrow";
  o.baselines = {Baseline::kConstantVelocity, Baseline::kConstantAccelYawRate};
  o.out_dir = dir + "/report";
  o.bootstrap_resamples = 200;
  o.figures = false;
  ASSERT_TRUE(RunEval(o).ok());
  auto text = ReadFileToString(dir + "/report/metrics.json");
  ASSERT_TRUE(text.ok());
  const json m = json::parse(*text);
  const json& cv = m["cv"];
  EXPECT_EQ(cv["n"], 195);
  EXPECT_EQ(cv["selection"], "single");
  EXPECT_NEAR(cv["at_time"]["l2_1s"].get<double>(), 0.302, 5e-4);
  EXPECT_NEAR(cv["at_time"]["l2_2s"].get<double>(), 0.903, 5e-4);
  EXPECT_NEAR(cv["at_time"]["l2_3s"].get<double>(), 1.805, 5e-4);
  EXPECT_NEAR(cv["at_time"]["l2_6s"].get<double>(), 5.954, 5e-4);
  // The averaged convention is smaller at every horizon (errors grow with t).
  EXPECT_LT(cv["averaged"]["l2_3s"].get<double>(), cv["at_time"]["l2_3s"].get<double>());
  EXPECT_EQ(m["ca_yr"]["n"], 195);
  std::printf("cv on the 195 mini_train records: at-time L2 1/2/3/6 s = %.3f / %.3f / %.3f / %.3f m; "
              "ca_yr: %.3f / %.3f / %.3f / %.3f m\n",
              cv["at_time"]["l2_1s"].get<double>(), cv["at_time"]["l2_2s"].get<double>(),
              cv["at_time"]["l2_3s"].get<double>(), cv["at_time"]["l2_6s"].get<double>(),
              m["ca_yr"]["at_time"]["l2_1s"].get<double>(), m["ca_yr"]["at_time"]["l2_2s"].get<double>(),
              m["ca_yr"]["at_time"]["l2_3s"].get<double>(), m["ca_yr"]["at_time"]["l2_6s"].get<double>());
}

}  // namespace
}  // namespace navidrive::eval
