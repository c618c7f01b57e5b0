// eval-l2 import on clips nusc-slice wrote: every layout and frame gives back the plan that was
// written, checked against the clips' own truth and poses; bad files fail naming file and line.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>

#include "clip/clips_shard.h"
#include "clip/slicer.h"
#include "eval/planner_import.h"
#include "eval/report.h"
#include "synth/synth.h"
#include "test_clips.h"

namespace navidrive::eval {
namespace {

namespace fs = std::filesystem;

struct Clip {
  std::string token;
  std::vector<double> truth;  // 12 x (x, y), ego frame
  double tx = 0, ty = 0, yaw = 0;
};

class PlannerImportTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(testing::TempDir("planner_import"));
    synth::SynthOptions so;
    so.out_dir = *dir_ + "/data";
    so.num_scenes = 1;
    so.samples_per_scene = 20;
    so.images = 0;
    so.overwrite = true;
    ASSERT_TRUE(synth::RunSynth(so).ok());
    clip::SliceOptions o;
    o.dataroot = so.out_dir;
    o.version = "v1.0-mini";
    o.out_path = *dir_ + "/clips.arrow";
    ASSERT_TRUE(clip::RunSlice(o).ok());
    clips_ = new std::vector<Clip>;
    auto reader = clip::ClipsReader::Open(o.out_path).value();
    clip::ClipsBatch b = reader->ReadBatch(0).value();
    for (int64_t i = 0; i < b.num_rows; ++i) {
      Clip c{std::string(b.token[i]), {}};
      for (int w = 0; w < 12; ++w) c.truth.insert(c.truth.end(), {b.wp_future.at(i, 3 * w), b.wp_future.at(i, 3 * w + 1)});
      const double* p = b.ego_pose_world->row(i);
      c.tx = p[0], c.ty = p[1];
      c.yaw = std::atan2(2 * (p[3] * p[6] + p[4] * p[5]), 1 - 2 * (p[5] * p[5] + p[6] * p[6]));
      clips_->push_back(c);
    }
  }
  static std::string Write(const std::string& name, const std::string& text) {
    std::ofstream(*dir_ + "/" + name) << text;
    return *dir_ + "/" + name;
  }
  static PlannerImportOptions Options(const std::string& input, PlannerFrame frame = PlannerFrame::kEgo) {
    PlannerImportOptions o;
    o.input_path = input;
    o.clips_path = *dir_ + "/clips.arrow";
    o.out_path = *dir_ + "/out.arrow";
    o.frame = frame;
    std::error_code ec;
    fs::remove(o.out_path, ec);
    return o;
  }
  // eval-l2's at-time Avg. of the imported shard (the truth: 0).
  static double ScoredAvg(const std::string& predictions) {
    EvalOptions o;
    o.clips_path = *dir_ + "/clips.arrow";
    o.predictions_paths = {predictions};
    o.names = {"plan"};
    o.out_dir = *dir_ + "/report";
    o.baselines.clear();
    o.figures = false;
    o.bootstrap_resamples = 10;
    EvalResult r;
    EXPECT_TRUE(RunEval(o, &r).ok());
    return r.entries.at(0).summary.mean[kAtTimeAvg];
  }
  static std::string Points(const std::vector<double>& xy, int waypoints = 12) {
    std::string s = "[";
    for (int w = 0; w < waypoints; ++w) s += fmt::format("{}[{:.17g}, {:.17g}]", w ? ", " : "", xy[2 * w], xy[2 * w + 1]);
    return s + "]";
  }
  static std::string* dir_;
  static std::vector<Clip>* clips_;
};
std::string* PlannerImportTest::dir_ = nullptr;
std::vector<Clip>* PlannerImportTest::clips_ = nullptr;

// The truth written as a plan scores 0 in every layout and frame; the ego frame converted by hand.
TEST_F(PlannerImportTest, EveryLayoutAndFrameGivesBackThePlan) {
  std::string ego, nusc, world, csv = "token,candidate,step,x,y,score\n";
  for (const Clip& c : *clips_) {
    std::vector<double> n(24), g(24), off(24);
    for (int w = 0; w < 12; ++w) {
      const double x = c.truth[2 * w], y = c.truth[2 * w + 1];
      n[2 * w] = -y, n[2 * w + 1] = x;  // x right, y forward
      g[2 * w] = c.tx + std::cos(c.yaw) * x - std::sin(c.yaw) * y;
      g[2 * w + 1] = c.ty + std::sin(c.yaw) * x + std::cos(c.yaw) * y;
      off[2 * w] = x, off[2 * w + 1] = y + 3;
      csv += fmt::format("{},0,{},{:.17g},{:.17g},0.2\n{},1,{},{:.17g},{:.17g},0.9\n", c.token, w + 1, off[2 * w],
                         off[2 * w + 1], c.token, w + 1, x, y);
    }
    ego += fmt::format("{{\"token\": \"{}\", \"waypoints\": {}}}\n", c.token, Points(c.truth));
    nusc += fmt::format("{{\"sample_token\": \"{}\", \"trajectory\": {}}}\n", c.token, Points(n));
    world += fmt::format("{{\"token\": \"{}\", \"trajectories\": [{}], \"scores\": [1]}}\n", c.token, Points(g));
  }
  PlannerImportStats st;
  ASSERT_TRUE(ImportPlanner(Options(Write("ego.jsonl", ego)), &st).ok());
  EXPECT_EQ(st.rows_written, static_cast<int64_t>(clips_->size()));
  EXPECT_EQ(st.moving_backwards, 0);
  EXPECT_NEAR(ScoredAvg(*dir_ + "/out.arrow"), 0.0, 1e-9);
  ASSERT_TRUE(ImportPlanner(Options(Write("nusc.jsonl", nusc), PlannerFrame::kNuScenes)).ok());
  EXPECT_NEAR(ScoredAvg(*dir_ + "/out.arrow"), 0.0, 1e-9);
  ASSERT_TRUE(ImportPlanner(Options(Write("world.jsonl", world), PlannerFrame::kGlobal)).ok());
  EXPECT_NEAR(ScoredAvg(*dir_ + "/out.arrow"), 0.0, 1e-6);
  // CSV, two candidates: the better-scored (the truth) is written first, so it is the single one.
  ASSERT_TRUE(ImportPlanner(Options(Write("two.csv", csv)), &st).ok());
  EXPECT_EQ(st.k, 2);
  EvalOptions o;
  o.clips_path = *dir_ + "/clips.arrow";
  o.predictions_paths = {*dir_ + "/out.arrow"};
  o.out_dir = *dir_ + "/report2";
  o.baselines.clear();
  o.figures = false;
  o.bootstrap_resamples = 10;
  EvalResult r;
  ASSERT_TRUE(RunEval(o, &r).ok());
  ASSERT_EQ(r.entries.size(), 2u);
  EXPECT_EQ(r.entries[1].name, "out.single");
  EXPECT_NEAR(r.entries[1].summary.mean[kAtTimeAvg], 0.0, 1e-9);
  // The nuScenes-frame plan read as ego points sideways: the import warns (counted here).
  ASSERT_TRUE(ImportPlanner(Options(*dir_ + "/nusc.jsonl"), &st).ok());
  EXPECT_GT(2 * st.moving_backwards, st.moving);
}

// A 3 s plan (6 waypoints) is scored at 1 / 2 / 3 s; tokens that are no clip are counted and named.
TEST_F(PlannerImportTest, ShortPlansAndUnknownTokens) {
  std::string text;
  for (const Clip& c : *clips_) text += fmt::format("{{\"token\": \"{}\", \"waypoints\": {}}}\n", c.token, Points(c.truth, 6));
  for (int i = 0; i < 7; ++i) text += fmt::format("{{\"token\": \"nope{}\", \"waypoints\": {}}}\n", i, Points(clips_->front().truth, 6));
  PlannerImportStats st;
  ASSERT_TRUE(ImportPlanner(Options(Write("short.jsonl", text)), &st).ok());
  EXPECT_EQ(st.waypoints, 6);
  EXPECT_EQ(st.not_in_clips, 7);
  EXPECT_EQ(st.not_in_clips_examples, (std::vector<std::string>{"nope0", "nope1", "nope2", "nope3", "nope4"}));
  EXPECT_NEAR(ScoredAvg(*dir_ + "/out.arrow"), 0.0, 1e-9);
}

TEST_F(PlannerImportTest, BadFilesFailNamingTheLineAndWriteNothing) {
  const std::string t = clips_->front().token, u = clips_->back().token;
  const std::string twelve = Points(clips_->front().truth);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"seven.jsonl", fmt::format("{{\"token\": \"{}\", \"waypoints\": {}}}\n", t, Points(clips_->front().truth, 7))},
      {"twice.jsonl", fmt::format("{{\"token\": \"{}\", \"waypoints\": {}}}\n\n{{\"token\": \"{}\", \"waypoints\": {}}}\n", t,
                                  twelve, t, twelve)},
      {"mixed.jsonl", fmt::format("{{\"token\": \"{}\", \"waypoints\": {}}}\n{{\"token\": \"{}\", \"waypoints\": {}}}\n", t,
                                  twelve, u, Points(clips_->front().truth, 6))},
      {"nan.csv", fmt::format("token,step,x,y\n{0},1,nan,0\n{0},2,1,0\n{0},3,2,0\n{0},4,3,0\n{0},5,4,0\n{0},6,5,0\n", t)},
      {"none.jsonl", "{\"token\": \"zzz\", \"waypoints\": [[1, 2], [3, 4], [5, 6], [7, 8], [9, 10], [11, 12]]}\n"},
      {"broken.jsonl", "{\"token\": \"a\", \"waypoints\": [[1, 2]]} {\"token\": \"b\"}\n"},
  };
  const std::vector<std::string> expected = {
      "seven.jsonl:1: token " + t + ": 7 waypoints; expected 12 (6 s at 2 Hz) or 6 (3 s)",
      "twice.jsonl:3: token " + t + " again (line 1): one row per clip",
      "mixed.jsonl:2: token " + u + ": 6 waypoints, but line 1 has 12",
      "nan.csv:2: token " + t + ": candidate 0, waypoint 1: x = nan (not a finite coordinate",
      "none.jsonl: none of its 1 rows is a clip of",
      "broken.jsonl:1: not one JSON object (a line holds one record)",
  };
  for (size_t i = 0; i < cases.size(); ++i) {
    const Status st = ImportPlanner(Options(Write(cases[i].first, cases[i].second)));
    EXPECT_EQ(st.code(), StatusCode::kInvalidData) << cases[i].first;
    EXPECT_NE(st.message().find(expected[i]), std::string::npos) << st.message();
    EXPECT_FALSE(fs::exists(*dir_ + "/out.arrow")) << cases[i].first;
  }
}

}  // namespace
}  // namespace navidrive::eval
