// Prediction (driver.h Predict) from models trained for a step or two.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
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

TEST(Predict, RandomWeightsStillParseIntoTwelveWaypoints) {
  const fs::path data = TempDir("random_data");
  WriteShards(data, FourRows(), /*images=*/true);
  const fs::path model = TempDir("random_model");
  TrainOptions o = TinyTrain(data, model);
  o.model.image = true;  // the CNN path too
  o.prompt.image = true;
  o.max_steps = 1;
  o.epochs = 1;
  ASSERT_TRUE(Train(o).ok());
  PredictOptions p;
  p.model_dir = model.string();
  p.shards = PathsIn(data);
  p.out_path = (model / "pred.arrow").string();
  p.k = 4;
  p.batch_size = 3;  // a partial last batch
  auto ps = Predict(p);
  ASSERT_TRUE(ps.ok()) << ps.status().ToString();
  EXPECT_EQ(ps->rows, 4);
  EXPECT_EQ(ps->candidates, 16);
  EXPECT_EQ(ps->parse_failures, 0);
  // Same seed, same candidates (per-row RNG: batching does not matter).
  p.batch_size = 4;
  p.out_path = (model / "pred2.arrow").string();
  ASSERT_TRUE(Predict(p).ok());
  EXPECT_EQ(WaypointValues((model / "pred.arrow").string()), WaypointValues(p.out_path));
  // Without the grammar a random model rarely emits 12 well-formed pairs.
  p.constrained = false;
  p.out_path = (model / "pred3.arrow").string();
  auto un = Predict(p);
  ASSERT_TRUE(un.ok());
  EXPECT_GT(un->parse_failures, 0);
}

// A model trained with reasoning dropout predicts with --no-reason: the prompts are those of rows
// whose texts are empty (the reasoning block left out, nothing else), no reasons shard is read, and
// the shard's params say so.
TEST(Predict, NoReasonLeavesOutTheTextTheModelWasTrainedWith) {
  const fs::path data = TempDir("noreason_data");
  WriteShards(data, FourRows());
  std::vector<Row> blank = FourRows();
  for (Row& r : blank) r.reason = "";
  const fs::path empty_texts = TempDir("noreason_blank");
  WriteShards(empty_texts, blank);
  const fs::path model = TempDir("noreason_model");
  TrainOptions o = TinyTrain(data, model);
  o.reason_dropout = 0.5;
  ASSERT_TRUE(Train(o).ok());
  PredictOptions p;
  p.model_dir = model.string();
  p.shards = PathsIn(data);
  p.shards.reasons.clear();
  p.no_reason = true;
  p.k = 3;
  p.out_path = (model / "no_reason.arrow").string();
  ASSERT_TRUE(Predict(p).ok());
  p.no_reason = false;
  p.shards = PathsIn(empty_texts);
  p.out_path = (model / "empty_texts.arrow").string();
  ASSERT_TRUE(Predict(p).ok());
  EXPECT_EQ(WaypointValues((model / "no_reason.arrow").string()), WaypointValues(p.out_path));
  p.shards = PathsIn(data);
  p.out_path = (model / "own_texts.arrow").string();
  ASSERT_TRUE(Predict(p).ok());
  EXPECT_NE(WaypointValues((model / "no_reason.arrow").string()), WaypointValues(p.out_path));
  auto reader = ShardReader::Open((model / "no_reason.arrow").string()).value();
  const auto params = nlohmann::json::parse(ShardMetadata::FromSchema(reader->schema()).params_json);
  EXPECT_EQ(params.value("reason", true), false) << params.dump();
  auto with = ShardReader::Open(p.out_path).value();
  EXPECT_FALSE(nlohmann::json::parse(ShardMetadata::FromSchema(with->schema()).params_json).contains("reason"));
}

}  // namespace
}  // namespace navidrive::driver
