// The ego-MLP baseline (--model mlp).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "driver/driver.h"
#include "driver_fixture.h"
#include "shard/reader.h"

namespace navidrive::driver {
namespace {

using namespace navidrive::shard;
using namespace navidrive::driver::testing;
namespace fs = std::filesystem;

TEST(Mlp, BaselineTrainsAndPredictsOneCandidate) {
  const fs::path data = TempDir("mlp_data");
  WriteShards(data, FourRows());
  const fs::path model = TempDir("mlp_model");
  TrainOptions o = TinyTrain(data, model);
  o.model.kind = ModelKind::kMlp;
  o.prompt.reason = false;
  o.epochs = 300;
  o.batch_size = 4;
  o.lr = 3e-3;
  auto s = Train(o);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_LT(s->step_losses.back(), s->step_losses.front() * 0.2);
  PredictOptions p;
  p.model_dir = model.string();
  p.shards = PathsIn(data);
  p.out_path = (model / "pred.arrow").string();
  auto ps = Predict(p);
  ASSERT_TRUE(ps.ok()) << ps.status().ToString();
  EXPECT_EQ(ps->candidates, 4);
  // Trained on the four clips, the MLP must predict them better than constant velocity does from
  // their pasts (x = speed t, y = 0), whose error is the fixture's lateral offset alone: by hand,
  // the mean over waypoints i of |lateral (i + 1) + 0.01 index| is 0 for tok-a, 1.635 for tok-b,
  // 1.605 for tok-c (y = -0.25 (i + 1) + 0.02) and 0.03 for tok-d, 0.8175 m on average.
  const std::vector<Row> rows = FourRows();
  auto ade = [&](const std::vector<double>& pred) {
    double sum = 0;
    for (int r = 0; r < 4; ++r) {
      const std::vector<double> truth = FutureOf(rows[r], r);
      for (int w = 0; w < 12; ++w) {
        sum += std::hypot(pred[24 * r + 2 * w] - truth[3 * w], pred[24 * r + 2 * w + 1] - truth[3 * w + 1]);
      }
    }
    return sum / 48;
  };
  const std::vector<double> seen = WaypointValues((model / "pred.arrow").string());
  ASSERT_EQ(seen.size(), 4u * 24u);
  EXPECT_LT(ade(seen), (0.0 + 1.635 + 1.605 + 0.03) / 4);
  // A command the training set never had (Hard_Right) must not blow the input up: the one-hot
  // is not divided by a near-zero training spread. Its column's weights never trained, so the
  // prediction moves (ADE 2.8 m here), but it must stay better than knowing nothing of the clip:
  // the training set's mean future for every clip (ADE 6.7 m). Dividing the one-hot by the
  // spread floor (it reads as 10 sigma, the clamp) gives 13 m.
  std::vector<Row> unseen = rows;
  for (Row& r : unseen) r.command = "Hard_Right";
  const fs::path data2 = TempDir("mlp_unseen");
  WriteShards(data2, unseen);
  p.shards = PathsIn(data2);
  p.out_path = (data2 / "pred.arrow").string();
  ASSERT_TRUE(Predict(p).ok());
  const std::vector<double> other = WaypointValues(p.out_path);
  ASSERT_EQ(other.size(), seen.size());
  std::vector<double> mean_future(24, 0.0);
  for (int r = 0; r < 4; ++r) {
    const std::vector<double> truth = FutureOf(rows[r], r);
    for (int w = 0; w < 12; ++w) mean_future[2 * w] += truth[3 * w] / 4, mean_future[2 * w + 1] += truth[3 * w + 1] / 4;
  }
  std::vector<double> knowing_nothing;
  for (int r = 0; r < 4; ++r) knowing_nothing.insert(knowing_nothing.end(), mean_future.begin(), mean_future.end());
  const double nothing_ade = ade(knowing_nothing);
  EXPECT_NEAR(nothing_ade, 6.70, 0.01);  // by hand: x off by |speed - 4.5| t, y by about 0.25 (i + 1) for b and c
  EXPECT_LT(ade(other), nothing_ade);
  // Normalized inputs are clamped at 10 sigma: training had yaw rate 0 everywhere (std floor
  // 0.01), so 0.05 rad/s (5 sigma) moves the prediction, while 0.5 and 5 rad/s (50 and 500 sigma)
  // both read as 10 sigma and predict the same.
  auto with_yaw = [&](double yaw, const std::string& name) {
    std::vector<Row> r = FourRows();
    for (Row& x : r) x.yaw_rate = yaw;
    const fs::path d = TempDir(name);
    WriteShards(d, r);
    p.shards = PathsIn(d);
    p.out_path = (d / "pred.arrow").string();
    EXPECT_TRUE(Predict(p).ok());
    return WaypointValues(p.out_path);
  };
  EXPECT_NE(with_yaw(0.05, "mlp_yaw5"), seen);
  EXPECT_EQ(with_yaw(0.5, "mlp_yaw50"), with_yaw(5.0, "mlp_yaw500"));
}

}  // namespace
}  // namespace navidrive::driver
