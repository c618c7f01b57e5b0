// What the tables cannot show by themselves, by hand: a 3 s planner scored on the horizons it has,
// and entries scored on different clips (the notes, and the sanity verdict on the common clips).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "eval/report.h"
#include "test_clips.h"
#include "util/file.h"

namespace navidrive::eval {
namespace {

using nlohmann::json;
using testing::Straight;
using testing::TestClip;
using testing::TestPrediction;

json ReadJsonFile(const std::string& path) { return json::parse(std::ifstream(path)); }

// The straight 2 m/s truth off by dy laterally, its first `waypoints` waypoints (x, y).
std::vector<double> Shifted(double dy, int waypoints = 12) {
  const auto g = Straight(2.0);
  std::vector<double> v(g.begin(), g.begin() + 2 * waypoints);
  for (int i = 1; i < 2 * waypoints; i += 2) v[i] += dy;
  return v;
}

class CoverageTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::TempDir("eval_coverage"); }
  EvalOptions Options(const std::string& clips) const {
    EvalOptions o;
    o.clips_path = clips;
    o.out_dir = dir_ + "/report";
    o.bootstrap_resamples = 100;
    o.figures = false;
    o.baselines = {Baseline::kConstantVelocity};
    return o;
  }
  std::string dir_;
};

// 6 waypoints, as 12 values or as 24 whose last 12 are NaN: L2 1 m at 1 / 2 / 3 s in both
// conventions; 6 s, ADE, FDE, failure null; a row of 12 waypoints in the same shard is excluded.
TEST_F(CoverageTest, AThreeSecondPlannerIsScoredOnItsHorizons) {
  std::vector<TestClip> clips(3);
  for (int i = 0; i < 3; ++i) {
    clips[i].token = "c" + std::to_string(i);
    clips[i].gt = Straight(2.0);
    clips[i].speed = 2.0;
  }
  ASSERT_TRUE(testing::WriteTestClips(dir_ + "/clips.arrow", clips).ok());
  std::vector<double> padded = Shifted(1.0);
  std::fill(padded.begin() + 12, padded.end(), NAN);
  ASSERT_TRUE(testing::WriteTestPredictions(dir_ + "/short.arrow", {{"c0", {Shifted(1.0, 6)}},
                                                                     {"c1", {Shifted(1.0, 6)}},
                                                                     {"c2", {Shifted(1.0)}}})
                  .ok());
  ASSERT_TRUE(testing::WriteTestPredictions(dir_ + "/padded.arrow", {{"c0", {padded}}, {"c1", {padded}}}).ok());
  EvalOptions o = Options(dir_ + "/clips.arrow");
  o.predictions_paths = {dir_ + "/short.arrow", dir_ + "/padded.arrow"};
  ASSERT_TRUE(RunEval(o).ok());
  const json m = ReadJsonFile(dir_ + "/report/metrics.json");
  for (const char* name : {"short", "padded"}) {
    EXPECT_EQ(m[name]["n"], 2) << name;
    for (const char* key : {"l2_1s", "l2_2s", "l2_3s"}) {
      EXPECT_NEAR(m[name]["at_time"][key].get<double>(), 1.0, 1e-9) << name << key;
      EXPECT_NEAR(m[name]["averaged"][key].get<double>(), 1.0, 1e-9) << name << key;
    }
    EXPECT_TRUE(m[name]["at_time"]["l2_6s"].is_null()) << name;
    EXPECT_TRUE(m[name]["ade"].is_null()) << name;
    EXPECT_TRUE(m[name]["fde"].is_null()) << name;
    EXPECT_TRUE(m[name]["failure_rate"].is_null()) << name;
  }
  const json r = ReadJsonFile(dir_ + "/report/report.json");
  EXPECT_EQ(r["inputs"]["predictions"]["short"]["bad_input"]["excluded_by_reason"]["horizon_mismatch"], 1);
  EXPECT_EQ(r["inputs"]["predictions"]["short"]["waypoints"], 6);
  EXPECT_EQ(m["short"]["horizon_s"], 3.0);
  EXPECT_FALSE(m["cv"].contains("horizon_s"));
  auto md = ReadFileToString(dir_ + "/report/report.md");
  ASSERT_TRUE(md.ok());
  EXPECT_NE(md->find("`short` predicts 3 s (6 waypoints): it is scored at 1 / 2 / 3 s in both conventions"),
            std::string::npos)
      << *md;
}

// cv is exact on clips 0-6 and 2 m off on 7-9; the model predicts 7-9 only, 1 m off. On its own
// clips it averages 1 m against cv's 0.6 m over all ten, but on the clips both scored it beats cv.
TEST_F(CoverageTest, EntriesOnDifferentClipsAreComparedOnTheCommonOnes) {
  std::vector<TestClip> clips(10);
  std::vector<TestPrediction> preds;
  for (int i = 0; i < 10; ++i) {
    clips[i].token = "c" + std::to_string(i);
    clips[i].speed = 2.0;
    const auto truth = Shifted(i < 7 ? 0.0 : 2.0);
    std::copy(truth.begin(), truth.end(), clips[i].gt.begin());
    if (i >= 7) preds.push_back({clips[i].token, {Shifted(1.0)}});
  }
  ASSERT_TRUE(testing::WriteTestClips(dir_ + "/ten.arrow", clips).ok());
  ASSERT_TRUE(testing::WriteTestPredictions(dir_ + "/part.arrow", preds).ok());
  EvalOptions o = Options(dir_ + "/ten.arrow");
  o.predictions_paths = {dir_ + "/part.arrow"};
  o.summary = true;
  EvalResult result;
  ASSERT_TRUE(RunEval(o, &result).ok());
  const json s = ReadJsonFile(dir_ + "/report/report.json")["sanity"]["entries"]["part"];
  EXPECT_EQ(s["verdict"], "ok");
  EXPECT_EQ(s["common_clips"], 3);
  EXPECT_NEAR(s["at_time_avg_m"].get<double>(), 1.0, 1e-9);
  EXPECT_NEAR(s["cv_at_time_avg_m"].get<double>(), 2.0, 1e-9);
  EXPECT_NE(result.summary.find("Note: `part` scored 3 of the 10 clips (30.0 %): its figures are over those clips "
                                "only.\n"),
            std::string::npos)
      << result.summary;
  EXPECT_NE(result.summary.find("Note: The entries were scored on different clips (`part` n = 3, `cv` n = 10)"),
            std::string::npos)
      << result.summary;
  EXPECT_NE(result.summary.find("beats constant velocity on the at-time Avg. (each on the clips it and cv both "
                                "scored)"),
            std::string::npos)
      << result.summary;
}

// Two models on disjoint clips and no baseline to bridge them: nothing can be compared, exit 1.
TEST_F(CoverageTest, NoCommonClipIsAnError) {
  std::vector<TestClip> clips(2);
  for (int i = 0; i < 2; ++i) {
    clips[i].token = "c" + std::to_string(i);
    clips[i].gt = Straight(2.0);
    clips[i].speed = 2.0;
  }
  ASSERT_TRUE(testing::WriteTestClips(dir_ + "/two.arrow", clips).ok());
  ASSERT_TRUE(testing::WriteTestPredictions(dir_ + "/a.arrow", {{"c0", {Shifted(1.0)}}}).ok());
  ASSERT_TRUE(testing::WriteTestPredictions(dir_ + "/b.arrow", {{"c1", {Shifted(1.0)}}}).ok());
  EvalOptions o = Options(dir_ + "/two.arrow");
  o.baselines.clear();
  o.predictions_paths = {dir_ + "/a.arrow", dir_ + "/b.arrow"};
  o.out_dir = dir_ + "/disjoint";
  const Status st = RunEval(o);
  EXPECT_EQ(st.code(), StatusCode::kInvalidData);
  EXPECT_NE(st.message().find("the entries share no clip (`a` n = 1, `b` n = 1)"), std::string::npos) << st.message();
  EXPECT_FALSE(std::filesystem::exists(o.out_dir));
}

}  // namespace
}  // namespace navidrive::eval
