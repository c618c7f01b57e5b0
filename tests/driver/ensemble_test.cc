// An ensemble (--model given more than once, driver.h PredictOptions::ensemble): its models'
// samples pool before the consensus. The reference is the model alone: one model given twice
// must draw, choose and score exactly what it does alone, and another seed's model must change
// what is drawn.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "driver/driver.h"
#include "driver_fixture.h"
#include "shard/metadata.h"
#include "shard/reader.h"

namespace navidrive::driver {
namespace {

using namespace navidrive::shard;
using namespace navidrive::driver::testing;
namespace fs = std::filesystem;

struct Written {
  std::vector<double> waypoints;
  std::vector<std::string> texts;
  std::vector<double> logprobs;
  nlohmann::json params;
  std::vector<std::pair<std::string, std::string>> inputs;
};

Written ReadBack(const std::string& path) {
  Written w;
  w.waypoints = WaypointValues(path);
  auto reader = ShardReader::Open(path).value();
  const ShardMetadata meta = ShardMetadata::FromSchema(reader->schema());
  w.params = nlohmann::json::parse(meta.params_json);
  w.inputs = meta.input_hashes;
  auto batch = reader->ReadBatch(0).value();
  auto text_list = AsList(batch.column(reader->ColumnIndex("candidate_text").value())).value();
  auto texts = AsString(*text_list.child).value();
  for (int64_t i = 0; i < texts.length; ++i) w.texts.emplace_back(texts[i]);
  auto lp_list = AsList(batch.column(reader->ColumnIndex("candidate_logprob").value())).value();
  auto lps = AsNumeric<double>(*lp_list.child).value();
  w.logprobs.assign(lps.values, lps.values + lps.length);
  return w;
}

// A tiny LM trained for a few steps with `seed` (the models of one recipe differ by it).
fs::path Trained(const fs::path& data, const std::string& name, uint64_t seed, int width = 0) {
  const fs::path model = TempDir(name);
  TrainOptions o = TinyTrain(data, model);
  o.max_steps = 4;
  o.seed = seed;
  if (width > 0) o.model.d_model = width;
  const auto s = Train(o);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return model;
}

PredictOptions SamplesOf(const fs::path& model, const fs::path& data, const std::string& out, int samples) {
  PredictOptions p;
  p.model_dir = model.string();
  p.shards = PathsIn(data);
  p.out_path = (data / out).string();
  p.k = 3;
  p.samples = samples;
  p.temperature = 1.0;
  p.top_p = 1.0;
  p.batch_size = 1;  // no padding: the rows' logits do not depend on the batch
  p.threads = 1;
  return p;
}

class Ensemble : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    data_ = TempDir("ensemble_data");
    WriteShards(data_, FourRows());
    a_ = Trained(data_, "ensemble_a", 0);
    b_ = Trained(data_, "ensemble_b", 1);
  }
  static fs::path data_, a_, b_;
};
fs::path Ensemble::data_, Ensemble::a_, Ensemble::b_;

TEST_F(Ensemble, OneModelGivenTwiceSamplesChoosesAndScoresWhatItDoesAlone) {
  for (int samples : {12, 13}) {  // 6 + 6 and 7 + 6 rows
    SCOPED_TRACE(samples);
    PredictOptions alone = SamplesOf(a_, data_, "alone.arrow", samples);
    ASSERT_TRUE(Predict(alone).ok());
    PredictOptions twice = SamplesOf(a_, data_, "twice.arrow", samples);
    twice.ensemble = {a_.string()};
    const auto s = Predict(twice);
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    EXPECT_EQ(s->decoded_rows, 4 * samples);
    const Written w1 = ReadBack(alone.out_path), w2 = ReadBack(twice.out_path);
    ASSERT_EQ(w1.waypoints.size(), 4u * 3 * 24);
    EXPECT_EQ(w2.waypoints, w1.waypoints);
    EXPECT_EQ(w2.texts, w1.texts);
    ASSERT_EQ(w2.logprobs.size(), w1.logprobs.size());
    for (size_t i = 0; i < w1.logprobs.size(); ++i) EXPECT_NEAR(w2.logprobs[i], w1.logprobs[i], 1e-12) << i;
    EXPECT_FALSE(w1.params.contains("ensemble"));
    EXPECT_EQ(w2.params.at("ensemble"), 2);
    ASSERT_EQ(w2.inputs.size(), 3u);
    EXPECT_EQ(w2.inputs[2].first, "model_2");
    EXPECT_EQ(w2.inputs[2].second, w2.inputs[1].second);  // the same config twice
  }
}

TEST_F(Ensemble, AnotherSeedsModelDrawsItsShare) {
  PredictOptions alone_a = SamplesOf(a_, data_, "a.arrow", 12), alone_b = SamplesOf(b_, data_, "b.arrow", 12);
  ASSERT_TRUE(Predict(alone_a).ok());
  ASSERT_TRUE(Predict(alone_b).ok());
  PredictOptions ab = SamplesOf(a_, data_, "ab.arrow", 12), ba = SamplesOf(b_, data_, "ba.arrow", 12);
  ab.ensemble = {b_.string()};
  ba.ensemble = {a_.string()};
  ASSERT_TRUE(Predict(ab).ok());
  ASSERT_TRUE(Predict(ba).ok());
  const Written wa = ReadBack(alone_a.out_path), wb = ReadBack(alone_b.out_path);
  const Written wab = ReadBack(ab.out_path), wba = ReadBack(ba.out_path);
  ASSERT_NE(wa.texts, wb.texts);  // the two seeds' models differ
  EXPECT_NE(wab.texts, wa.texts);
  EXPECT_NE(wab.texts, wb.texts);
  EXPECT_NE(wab.texts, wba.texts);  // rows 0-5 by a and 6-11 by b, or the other way round
}

TEST_F(Ensemble, RefusesWhatCannotPool) {
  PredictOptions p = SamplesOf(a_, data_, "bad.arrow", 0);
  p.ensemble = {b_.string()};
  auto s = Predict(p);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("--samples must be at least 2"), std::string::npos) << s.status().ToString();

  const fs::path wide = Trained(data_, "ensemble_wide", 0, 48);
  p = SamplesOf(a_, data_, "bad.arrow", 8);
  p.ensemble = {wide.string()};
  s = Predict(p);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find(wide.string() + ": its config.json is not"), std::string::npos)
      << s.status().ToString();

  const fs::path mlp = TempDir("ensemble_mlp");
  TrainOptions o = TinyTrain(data_, mlp);
  o.model.kind = ModelKind::kMlp;
  o.max_steps = 1;
  ASSERT_TRUE(Train(o).ok());
  p = SamplesOf(mlp, data_, "bad.arrow", 8);
  p.ensemble = {mlp.string()};
  s = Predict(p);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("is an ego-MLP"), std::string::npos) << s.status().ToString();
  EXPECT_FALSE(fs::exists(data_ / "bad.arrow"));
}

}  // namespace
}  // namespace navidrive::driver
