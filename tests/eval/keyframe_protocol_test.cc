// eval-l2 on the clips of nusc-slice --protocol keyframe (nuScenes planning tables' protocol):
// every entry is scored at 1 / 2 / 3 s on the samples that hold 3 s of future, as VAD and ST-P3
// score them; the other samples are left out as short_future, and what a prediction says past 3 s
// is not scored.
#include <gtest/gtest.h>

#include <fstream>

#include <nlohmann/json.hpp>

#include "clip/clips_shard.h"
#include "clip/slicer.h"
#include "eval/report.h"
#include "synth/synth.h"
#include "test_clips.h"
#include "util/file.h"

namespace navidrive::eval {
namespace {

using json = nlohmann::json;

TEST(KeyframeProtocolEval, ScoresTheSamplesWithThreeSecondsOfFutureToThreeSeconds) {
  const std::string dir = testing::TempDir("keyframe_eval");
  synth::SynthOptions so;
  so.out_dir = dir + "/data";
  so.num_scenes = 2;
  so.samples_per_scene = 20;
  so.images = 0;
  so.overwrite = true;
  ASSERT_TRUE(synth::RunSynth(so).ok());
  clip::SliceOptions slice;
  slice.dataroot = so.out_dir;
  slice.version = "v1.0-mini";
  slice.protocol = clip::SliceProtocol::kKeyframe;
  slice.out_path = dir + "/clips.arrow";
  ASSERT_TRUE(clip::RunSlice(slice).ok());

  // Each sample's truth, 1 m off in x for the first 6 waypoints and 50 m off past them: 1 m at
  // every scored horizon, whatever the clip holds past 3 s.
  std::vector<testing::TestPrediction> preds;
  auto reader = clip::ClipsReader::Open(slice.out_path).value();
  reader->AcceptPartialClips();
  for (int b = 0; b < reader->num_batches(); ++b) {
    clip::ClipsBatch batch = reader->ReadBatch(b).value();
    for (int64_t i = 0; i < batch.num_rows; ++i) {
      std::vector<double> c(24);
      for (int w = 0; w < 12; ++w) {
        c[2 * w] = batch.wp_future.at(i, 3 * w) + (w < 6 ? 1.0 : 50.0);
        c[2 * w + 1] = batch.wp_future.at(i, 3 * w + 1) + (w < 6 ? 0.0 : 50.0);
      }
      preds.push_back({std::string(batch.token[i]), {c}});
    }
  }
  ASSERT_EQ(preds.size(), 40u);  // every sample of the 2 scenes of 20 (the CAN bus gives each an ego state)
  ASSERT_TRUE(testing::WriteTestPredictions(dir + "/shift.arrow", preds).ok());

  EvalOptions o;
  o.clips_path = slice.out_path;
  o.predictions_paths = {dir + "/shift.arrow"};
  o.out_dir = dir + "/report";
  o.bootstrap_resamples = 50;
  o.figures = false;
  o.baselines = {Baseline::kConstantVelocity};
  const Status st = RunEval(o);
  ASSERT_TRUE(st.ok()) << st.ToString();
  const json m = json::parse(std::ifstream(dir + "/report/metrics.json"));
  // A scene of 20 samples: its last 6 hold less than 3 s of future, 14 are scored.
  for (const char* name : {"shift", "cv"}) {
    EXPECT_EQ(m[name]["n"], 28) << name;
    EXPECT_EQ(m[name]["horizon_s"], 3.0) << name;
    EXPECT_TRUE(m[name]["at_time"]["l2_6s"].is_null()) << name;
    EXPECT_TRUE(m[name]["ade"].is_null()) << name;
  }
  for (const char* key : {"l2_1s", "l2_2s", "l2_3s"}) {
    EXPECT_NEAR(m["shift"]["at_time"][key].get<double>(), 1.0, 1e-9) << key;
    EXPECT_NEAR(m["shift"]["averaged"][key].get<double>(), 1.0, 1e-9) << key;
  }
  // UniAD's rule: all 40 samples count, a step a sample does not hold adds 0. A scene's last 6
  // samples hold 5, 4, 3, 2, 1 and 0 future keyframes: 4 of them the step at 1 s (index 1), 2 the
  // one at 2 s (index 3), none the one at 3 s. So (28 + 8) / 40, (28 + 4) / 40 and 28 / 40.
  const json& u = m["shift"]["at_time_uniad"];
  EXPECT_EQ(u["n"], 40);
  EXPECT_NEAR(u["l2_1s"].get<double>(), 0.9, 1e-9);
  EXPECT_NEAR(u["l2_2s"].get<double>(), 0.8, 1e-9);
  EXPECT_NEAR(u["l2_3s"].get<double>(), 0.7, 1e-9);
  // cv at 3 s: the same 28 errors over 40.
  EXPECT_EQ(m["cv"]["at_time_uniad"]["n"], 40);
  EXPECT_NEAR(m["cv"]["at_time_uniad"]["l2_3s"].get<double>(), m["cv"]["at_time"]["l2_3s"].get<double>() * 28 / 40,
              1e-6);
  const json r = json::parse(std::ifstream(dir + "/report/report.json"));
  EXPECT_EQ(r["inputs"]["predictions"]["shift"]["bad_input"]["excluded_by_reason"]["short_future"], 12);
  auto md = ReadFileToString(dir + "/report/report.md");
  ASSERT_TRUE(md.ok());
  EXPECT_NE(md->find("keyframe protocol"), std::string::npos) << *md;
  EXPECT_NE(md->find("28 of 40 samples"), std::string::npos) << *md;
}

}  // namespace
}  // namespace navidrive::eval
