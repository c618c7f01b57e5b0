// Bad prediction rows are excluded under a named reason and counted, never averaged in.
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "eval/inputs.h"
#include "test_clips.h"

namespace navidrive::eval {
namespace {

using testing::Straight;
using testing::TestClip;
using testing::TestPrediction;

std::vector<double> Traj(const std::array<double, 24>& g, double dy) {
  std::vector<double> v(g.begin(), g.end());
  for (int i = 0; i < 12; ++i) v[2 * i + 1] += dy;
  return v;
}

class InputsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::TempDir("eval_inputs");
    std::vector<TestClip> clips;
    for (int i = 0; i < 6; ++i) {
      TestClip c;
      c.token = "t" + std::to_string(i);
      c.gt = Straight(2.0);
      c.speed = 2.0;
      clips.push_back(c);
    }
    clips[5].gt[7] = std::numeric_limits<double>::quiet_NaN();  // t5: broken ground truth
    ASSERT_TRUE(testing::WriteTestClips(dir_ + "/clips.arrow", clips).ok());
    auto loaded = LoadClips(dir_ + "/clips.arrow");
    ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
    clips_ = std::move(loaded).value();
  }
  std::string dir_;
  ClipTable clips_;
};

TEST_F(InputsTest, EveryBadRowIsCountedUnderItsReason) {
  const auto g = Straight(2.0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> with_nan = Traj(g, 0);
  with_nan[5] = nan;
  std::vector<double> short_candidate(22, 0.0);  // 11 points
  std::vector<TestPrediction> rows = {
      {"t0", {Traj(g, 1), Traj(g, 2)}},         // ok
      {"t1", {Traj(g, 1), short_candidate}},    // wrong waypoint count
      {"t2", {Traj(g, 1), with_nan}},           // NaN
      {"t3", {Traj(g, 1), Traj(g, 2)}},         // duplicate ...
      {"t3", {Traj(g, 1), Traj(g, 2)}},         // ... both rows out
      {"nope", {Traj(g, 1), Traj(g, 2)}},       // not in the clips
      {"t4", {}},                               // no candidates
      {std::nullopt, {Traj(g, 1), Traj(g, 2)}}, // null token
      {"t5", {Traj(g, 1), Traj(g, 2)}},         // ground truth NaN
  };
  ASSERT_TRUE(testing::WriteTestPredictions(dir_ + "/pred.arrow", rows).ok());
  auto p = LoadPredictions(dir_ + "/pred.arrow", "m", clips_, {});
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  const BadInputCounts& b = p->bad;
  EXPECT_EQ(b.rows_total, 9);
  EXPECT_EQ(b.rows_scored, 1);
  EXPECT_EQ(p->k, 2);
  EXPECT_EQ(b.excluded.at("wrong_waypoint_count"), 1);
  EXPECT_EQ(b.excluded.at("non_finite"), 1);
  EXPECT_EQ(b.excluded.at("duplicate_token"), 2);
  EXPECT_EQ(b.excluded.at("token_not_in_clips"), 1);
  EXPECT_EQ(b.excluded.at("no_candidates"), 1);
  EXPECT_EQ(b.excluded.at("null_row"), 1);
  EXPECT_EQ(b.excluded.at("gt_non_finite"), 1);
  EXPECT_EQ(b.total_excluded(), 8);
  ASSERT_EQ(p->clip_row.size(), 1u);
  EXPECT_EQ(p->clip_row[0], 0);
  EXPECT_DOUBLE_EQ(p->candidates(0)[1], 1.0);       // candidate 0, y of waypoint 0
  EXPECT_DOUBLE_EQ(p->candidates(0)[24 + 1], 2.0);  // candidate 1
}

TEST_F(InputsTest, DropInvalidCandidatesScoresTheRest) {
  const auto g = Straight(2.0);
  std::vector<double> with_nan = Traj(g, 0);
  with_nan[0] = std::numeric_limits<double>::infinity();
  std::vector<TestPrediction> rows = {{"t0", {Traj(g, 1), with_nan}}, {"t1", {with_nan, with_nan}}};
  ASSERT_TRUE(testing::WriteTestPredictions(dir_ + "/pred.arrow", rows).ok());
  LoadPredictionOptions o;
  o.drop_invalid_candidates = true;
  auto p = LoadPredictions(dir_ + "/pred.arrow", "m", clips_, o);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ(p->bad.rows_scored, 1);
  EXPECT_EQ(p->bad.rows_partial_k, 1);
  EXPECT_EQ(p->bad.candidates_dropped, 3);
  EXPECT_EQ(p->bad.excluded.at("non_finite"), 1);
  EXPECT_EQ(p->num_candidates[0], 1);
}

TEST_F(InputsTest, CandidateCountMustMatchK) {
  const auto g = Straight(2.0);
  std::vector<TestPrediction> rows = {{"t0", {Traj(g, 1), Traj(g, 2)}}, {"t1", {Traj(g, 1)}},
                                      {"t2", {Traj(g, 1), Traj(g, 2), Traj(g, 3)}}};
  ASSERT_TRUE(testing::WriteTestPredictions(dir_ + "/pred.arrow", rows).ok());
  auto p = LoadPredictions(dir_ + "/pred.arrow", "m", clips_, {});
  ASSERT_TRUE(p.ok());
  EXPECT_EQ(p->k, 2);
  EXPECT_EQ(p->bad.excluded.at("candidate_count_mismatch"), 2);
  // --k 1 takes the first candidate of every row.
  LoadPredictionOptions o;
  o.k = 1;
  auto q = LoadPredictions(dir_ + "/pred.arrow", "m", clips_, o);
  ASSERT_TRUE(q.ok());
  EXPECT_EQ(q->bad.rows_scored, 3);
}

TEST_F(InputsTest, KeyframeTimesOfTheWrongWidthAreAnError) {
  test_common::ClipsShardRow row;
  row.token = "x";
  test_common::ClipsShardColumns columns;
  columns.keyframe_times = true;
  columns.keyframe_time_width = 12;  // the future ones only
  const std::string path = dir_ + "/bad_times.arrow";
  ASSERT_TRUE(test_common::WriteClipsShard(path, {row}, columns).ok());
  auto loaded = LoadClips(path);
  ASSERT_FALSE(loaded.ok());
  const std::string message = loaded.status().ToString();
  EXPECT_NE(message.find(path), std::string::npos) << message;
  EXPECT_NE(message.find("'keyframe_time_s' is fixed_size_list<float64, 12>"), std::string::npos) << message;
  // Without the column the clips load, with no times.
  EXPECT_FALSE(clips_.has_keyframe_times);
  EXPECT_TRUE(clips_.nominal_gt_xy.empty());
}

TEST_F(InputsTest, ClipsWithDuplicateTokensAreAnError) {
  std::vector<TestClip> clips(2);
  clips[0].token = clips[1].token = "same";
  ASSERT_TRUE(testing::WriteTestClips(dir_ + "/dup.arrow", clips).ok());
  auto r = LoadClips(dir_ + "/dup.arrow");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("duplicate clip token same"), std::string::npos);
}

}  // namespace
}  // namespace navidrive::eval
