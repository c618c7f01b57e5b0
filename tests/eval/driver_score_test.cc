// driver-sft score: eval's scoring of one predictions shard, in the layout driver-sft prints.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "driver/data/score.h"
#include "eval/score_shard.h"
#include "test_clips.h"

namespace navidrive::eval {
namespace {

using nlohmann::ordered_json;
using testing::Ramp;
using testing::Straight;
using testing::TestClip;
using testing::TestPrediction;


class DriverScoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::TempDir("driver_score");
    TestClip a;
    a.token = "a";
    a.gt = Straight(2.0);
    a.speed = 2.0;  // cv is exact
    TestClip b = a, d = a;
    b.token = "b";
    d.token = "d";
    ASSERT_TRUE(testing::WriteTestClips(dir_ + "/clips.arrow", {a, b, d}).ok());
    // min-ADE picks s = 0.1 (a) and 0.3 (b): mean scale 0.2; single: 0.2 and 0.3, mean 0.25.
    // c is not in the clips, d has no candidates.
    const std::vector<TestPrediction> rows = {
        {"a", {Ramp(0.2), Ramp(0.1)}}, {"b", {Ramp(0.3), Ramp(0.4)}}, {"c", {Ramp(0), Ramp(0)}}, {"d", {}}};
    ASSERT_TRUE(testing::WriteTestPredictions(dir_ + "/pred.arrow", rows).ok());
  }
  std::string dir_;
};

TEST_F(DriverScoreTest, ScoresTheShardAsEvalDoes) {
  auto score = ScorePredictionShard(dir_ + "/clips.arrow", dir_ + "/pred.arrow");
  ASSERT_TRUE(score.ok()) << score.status().message();
  EXPECT_EQ(score->k, 2);
  EXPECT_EQ(score->bad.rows_total, 4);
  EXPECT_EQ(score->bad.rows_scored, 2);
  EXPECT_EQ(score->min_of_k.n, 2);
  EXPECT_NEAR(score->min_of_k.mean[kAtTime2s], 0.8, 1e-12);
  EXPECT_NEAR(score->single.mean[kAde], 1.625, 1e-12);
  EXPECT_EQ(score->constant_velocity.n, 2);  // the scored clips only, not d
  EXPECT_NEAR(score->constant_velocity.mean[kFde], 0.0, 1e-12);
}

TEST_F(DriverScoreTest, PrintsTheDriverLayoutWithHandValues) {
  driver::ScoreOptions o;
  o.clips_path = dir_ + "/clips.arrow";
  o.predictions_path = dir_ + "/pred.arrow";
  auto text = driver::ScorePredictions(o);
  ASSERT_TRUE(text.ok()) << text.status().message();
  const ordered_json j = ordered_json::parse(*text);
  std::vector<std::string> keys;
  for (const auto& [k, unused] : j.items()) keys.push_back(k);
  EXPECT_EQ(keys, (std::vector<std::string>{"predictions", "rows", "rows_without_candidates", "rows_not_in_clips",
                                            "single", "min_of_k", "constant_velocity"}));
  EXPECT_EQ(j["rows"], 4);
  EXPECT_EQ(j["rows_without_candidates"], 1);
  EXPECT_EQ(j["rows_not_in_clips"], 1);
  const ordered_json& single = j["single"];
  keys.clear();
  for (const auto& [k, unused] : single.items()) keys.push_back(k);
  EXPECT_EQ(keys, (std::vector<std::string>{"selection", "at_time", "at_time_avg", "averaged", "averaged_avg", "ade",
                                            "fde", "n"}));
  EXPECT_EQ(single["selection"], "single");
  // Mean scale 0.25: at-time 2 S t, averaged up to waypoint k S (k + 2) / 2, ADE 6.5 S, FDE 12 S.
  EXPECT_NEAR(single["at_time"]["l2_1s"].get<double>(), 0.5, 1e-12);
  EXPECT_NEAR(single["at_time"]["l2_2s"].get<double>(), 1.0, 1e-12);
  EXPECT_NEAR(single["at_time"]["l2_3s"].get<double>(), 1.5, 1e-12);
  EXPECT_NEAR(single["at_time"]["l2_6s"].get<double>(), 3.0, 1e-12);
  EXPECT_NEAR(single["at_time_avg"].get<double>(), 1.0, 1e-12);
  EXPECT_NEAR(single["averaged"]["l2_1s"].get<double>(), 0.375, 1e-12);
  EXPECT_NEAR(single["averaged"]["l2_2s"].get<double>(), 0.625, 1e-12);
  EXPECT_NEAR(single["averaged"]["l2_3s"].get<double>(), 0.875, 1e-12);
  EXPECT_NEAR(single["averaged_avg"].get<double>(), 0.625, 1e-12);
  EXPECT_NEAR(single["ade"].get<double>(), 1.625, 1e-12);
  EXPECT_NEAR(single["fde"].get<double>(), 3.0, 1e-12);
  EXPECT_EQ(single["n"], 2);
  const ordered_json& min_k = j["min_of_k"];
  EXPECT_EQ(min_k["selection"], "min_ade_of_k");
  EXPECT_EQ(min_k["k"], 2);
  EXPECT_NEAR(min_k["at_time"]["l2_3s"].get<double>(), 1.2, 1e-12);
  EXPECT_NEAR(min_k["averaged"]["l2_2s"].get<double>(), 0.5, 1e-12);
  EXPECT_NEAR(min_k["at_time_avg"].get<double>(), 0.8, 1e-12);
  EXPECT_NEAR(min_k["ade"].get<double>(), 1.3, 1e-12);
  EXPECT_NEAR(j["constant_velocity"]["ade"].get<double>(), 0.0, 1e-12);
  EXPECT_EQ(j["constant_velocity"]["n"], 2);
}

TEST_F(DriverScoreTest, NothingScoredGivesNull) {
  ASSERT_TRUE(testing::WriteTestPredictions(dir_ + "/none.arrow", {{"zzz", {Ramp(0)}}}).ok());
  driver::ScoreOptions o;
  o.clips_path = dir_ + "/clips.arrow";
  o.predictions_path = dir_ + "/none.arrow";
  auto text = driver::ScorePredictions(o);
  ASSERT_TRUE(text.ok());
  const ordered_json j = ordered_json::parse(*text);
  EXPECT_EQ(j["single"]["n"], 0);
  EXPECT_TRUE(j["single"]["ade"].is_null());
  EXPECT_TRUE(j["min_of_k"]["at_time"]["l2_1s"].is_null());
  EXPECT_EQ(text->find("NaN"), std::string::npos);
}

TEST_F(DriverScoreTest, UsageErrors) {
  driver::ScoreOptions o;
  EXPECT_EQ(driver::ScorePredictions(o).status().code(), StatusCode::kInvalidArgument);
  o.clips_path = dir_ + "/clips.arrow";
  EXPECT_NE(o.Check().message().find("--predictions"), std::string::npos);
}

}  // namespace
}  // namespace navidrive::eval
