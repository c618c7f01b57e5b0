// Training (driver.h Train) on the four-row fixture with the tiny preset.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "driver/driver.h"
#include "driver/model/model_dir.h"
#include "driver/train/tfevents.h"
#include "event_file_reader.h"
#include "shard/reader.h"
#include "util/file.h"
#include "driver_fixture.h"

namespace navidrive::driver {
namespace {

using namespace navidrive::shard;
using namespace navidrive::driver::testing;
namespace fs = std::filesystem;

TEST(Train, SameLossCurveTwiceAndResumeMatches) {
  const fs::path data = TempDir("det_data");
  WriteShards(data, FourRows());
  auto a = Train(TinyTrain(data, TempDir("det_a")));
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  auto b = Train(TinyTrain(data, TempDir("det_b")));
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  ASSERT_EQ(a->step_losses.size(), 2u);  // 4 examples / (2 x 2) = 1 step per epoch, 2 epochs
  EXPECT_EQ(a->step_losses, b->step_losses);
  EXPECT_GT(a->step_losses[0], 3.0);  // ~ln(vocab) at random init
  TrainOptions other = TinyTrain(data, TempDir("det_c"));
  other.seed = 7;
  EXPECT_NE(Train(other)->step_losses, a->step_losses);
  // 1 epoch, then --resume to 2: the same curve as 2 epochs straight.
  const fs::path rdir = TempDir("det_resume");
  TrainOptions first = TinyTrain(data, rdir);
  first.epochs = 1;
  ASSERT_TRUE(Train(first).ok());
  EXPECT_TRUE(fs::exists(rdir / "checkpoints" / "epoch-1.pt"));
  TrainOptions second = TinyTrain(data, rdir);
  second.resume = true;
  auto r = Train(second);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->start_epoch, 1);
  ASSERT_EQ(r->step_losses.size(), 1u);
  EXPECT_NEAR(r->step_losses[0], a->step_losses[1], 1e-5);
  std::ifstream csv(rdir / "metrics.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header, "epoch,step,kind,lr,loss,target_tokens,tokens_per_s");
  // The TensorBoard file: one (the resumed run's replaces the first run's), holding both epochs'
  // losses, the one kept from before the resume included.
  std::vector<fs::path> events;
  for (const auto& e : fs::directory_iterator(rdir)) {
    if (e.path().filename().string().find("tfevents") != std::string::npos) events.push_back(e.path());
  }
  ASSERT_EQ(events.size(), 1u);
  std::string version;
  const auto scalars = ReadEventFile(events[0], &version);
  EXPECT_EQ(version, "brain.Event:2");
  std::vector<std::pair<int64_t, float>> losses;
  for (const auto& r : scalars) {
    if (r.tag == "train/loss") losses.emplace_back(r.step, r.value);
  }
  ASSERT_EQ(losses.size(), 2u);
  EXPECT_EQ(losses[0].first, 0);
  EXPECT_EQ(losses[1].first, 1);
  EXPECT_NEAR(losses[0].second, a->step_losses[0], 1e-5);
  EXPECT_NEAR(losses[1].second, r->step_losses[0], 1e-5);
}

// A model trained before the step bound (its config.json has no "decode") resumes, and its
// config gets this run's bound; another model option is still refused.
TEST(Train, ResumesAModelWrittenBeforeTheStepBound) {
  const fs::path data = TempDir("resume_old_data");
  WriteShards(data, FourRows());
  const fs::path dir = TempDir("resume_old");
  TrainOptions first = TinyTrain(data, dir);
  first.epochs = 1;
  ASSERT_TRUE(Train(first).ok());
  auto cfg = nlohmann::ordered_json::parse(*ReadFileToString((dir / "config.json").string()));
  ASSERT_TRUE(cfg.contains("decode"));
  cfg.erase("decode");
  ASSERT_TRUE(WriteFileAtomic((dir / "config.json").string(), cfg.dump(2) + "\n").ok());
  TrainOptions second = TinyTrain(data, dir);
  second.resume = true;
  auto r = Train(second);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->start_epoch, 1);
  const auto after = nlohmann::json::parse(*ReadFileToString((dir / "config.json").string()));
  EXPECT_EQ(after["decode"]["max_step_m"], 25);
  TrainOptions other = TinyTrain(data, dir);
  other.resume = true;
  other.epochs = 3;
  other.model.d_ff *= 2;
  auto refused = Train(other);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("other model or prompt options"), std::string::npos);
}

TEST(Train, OverfitsFourExamplesAndPredictsTheirWaypoints) {
  const fs::path data = TempDir("overfit_data");
  const auto rows = FourRows();
  WriteShards(data, rows);
  const fs::path model = TempDir("overfit_model");
  TrainOptions o = TinyTrain(data, model);
  o.prompt.reason = false;  // shorter sequences: faster
  o.epochs = 160;
  o.grad_accum = 1;
  o.batch_size = 4;
  o.lr = 3e-3;
  o.warmup_frac = 0.05;
  o.threads = 1;  // 2 threads under a parallel ctest oversubscribe the cores (OpenMP spin-waits)
  auto s = Train(o);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_LT(s->step_losses.back(), 0.05);
  PredictOptions p;
  p.model_dir = model.string();
  p.shards = PathsIn(data);
  p.out_path = (model / "pred.arrow").string();
  p.k = 3;
  auto ps = Predict(p);
  ASSERT_TRUE(ps.ok()) << ps.status().ToString();
  EXPECT_EQ(ps->parse_failures, 0);
  EXPECT_EQ(ps->candidates, 12);
  auto reader = ShardReader::Open(p.out_path).value();
  auto batch = reader->ReadBatch(0).value();
  auto list = AsList(batch.column(reader->ColumnIndex("waypoints").value())).value();
  auto xy = AsFlatFixedSizeList<double>(*list.child, 24).value();
  for (int i = 0; i < 4; ++i) {
    const std::vector<double> want = FutureOf(rows[i], i);
    const int64_t c = list.begin(i);  // greedy candidate
    for (int w = 0; w < 12; ++w) {
      EXPECT_NEAR(xy[24 * c + 2 * w], want[3 * w], 0.011) << "row " << i << " waypoint " << w;
      EXPECT_NEAR(xy[24 * c + 2 * w + 1], want[3 * w + 1], 0.011) << "row " << i << " waypoint " << w;
    }
  }
  // Consensus of 8 samples: 3 candidates per row, the first (their median) on the memorized
  // waypoints too, its log-prob scored by a full forward pass. Where its text is the greedy one,
  // that score must equal the log-prob the KV-cached decoder summed for the greedy candidate.
  auto lps = [](const std::string& path) {
    auto r = ShardReader::Open(path).value();
    auto b = r->ReadBatch(0).value();
    auto l = AsList(b.column(r->ColumnIndex("candidate_logprob").value())).value();
    auto t = AsList(b.column(r->ColumnIndex("candidate_text").value())).value();
    auto lv = AsNumeric<double>(*l.child).value();
    auto tv = AsString(*t.child).value();
    std::vector<std::pair<std::string, double>> first;
    for (int i = 0; i < 4; ++i) first.emplace_back(std::string(tv[t.begin(i)]), lv[l.begin(i)]);
    return first;
  };
  const auto greedy = lps(p.out_path);
  p.samples = 8;
  p.out_path = (model / "pred_consensus.arrow").string();
  ps = Predict(p);
  ASSERT_TRUE(ps.ok()) << ps.status().ToString();
  EXPECT_EQ(ps->candidates, 12);
  EXPECT_EQ(ps->parse_failures, 0);
  const std::vector<double> cons = WaypointValues(p.out_path);
  ASSERT_EQ(cons.size(), 4u * 3u * 24u);
  const auto first = lps(p.out_path);
  int same_text = 0;
  for (int i = 0; i < 4; ++i) {
    const std::vector<double> want = FutureOf(rows[i], i);
    for (int w = 0; w < 12; ++w) EXPECT_NEAR(cons[72 * i + 2 * w], want[3 * w], 0.021) << "row " << i;
    EXPECT_LE(first[i].second, 0.0);
    EXPECT_GT(first[i].second, -20.0);  // a memorized text; an unrelated one scores hundreds of nats lower
    if (first[i].first == greedy[i].first) {
      ++same_text;
      EXPECT_NEAR(first[i].second, greedy[i].second, 1e-3) << "row " << i;
    }
  }
  EXPECT_GT(same_text, 0);
  // The default selection is risk; --select clusters draws the same samples (per-row seeds), so
  // candidate 0, their median, is the same.
  EXPECT_EQ(p.select, Selection::kRisk);
  p.select = Selection::kClusters;
  p.out_path = (model / "pred_clusters.arrow").string();
  ASSERT_TRUE(Predict(p).ok());
  const std::vector<double> clusters = WaypointValues(p.out_path);
  ASSERT_EQ(clusters.size(), cons.size());
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 24; ++j) EXPECT_EQ(clusters[72 * i + j], cons[72 * i + j]) << "row " << i;
  }
  p.select = Selection::kRisk;
  p.samples = 2;  // fewer than k
  EXPECT_FALSE(Predict(p).ok());

  // --init: fine-tuning starts from the overfit weights (first-step loss near the final one, not
  // ~ln(vocab)), with its tokenizer and architecture whatever the preset flags say.
  const fs::path tuned = TempDir("init_model");
  TrainOptions f = TinyTrain(data, tuned);
  f.prompt.reason = false;
  f.init_dir = model.string();
  f.model.n_layers = 5;  // ignored: the init model's architecture wins
  f.epochs = 1;
  f.grad_accum = 1;
  f.batch_size = 4;
  f.lr = 1e-5;
  auto fs_ = Train(f);
  ASSERT_TRUE(fs_.ok()) << fs_.status().ToString();
  EXPECT_LT(fs_->step_losses[0], 0.1);
  EXPECT_EQ(ReadFileToString((tuned / "tokenizer.json").string()).value(),
            ReadFileToString((model / "tokenizer.json").string()).value());
  std::ifstream ca(model / "config.json"), cb(tuned / "config.json");
  EXPECT_EQ(nlohmann::json::parse(ca)["model"], nlohmann::json::parse(cb)["model"]);
  f.prompt.image = f.model.image = true;  // the init model has no image encoder
  WriteShards(data, rows, /*images=*/true);
  f.out_dir = TempDir("init_image").string();
  auto bad = Train(f);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().ToString().find("image encoder"), std::string::npos) << bad.status().ToString();
  f.prompt.image = f.model.image = false;
  f.init_dir = (model / "missing").string();
  bad = Train(f);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().ToString().find("--init"), std::string::npos) << bad.status().ToString();
}

TEST(Train, NoCommandHidesTheCommandFromTheEgoEncoderToo) {
  const auto rows = FourRows();
  const fs::path data = TempDir("nocmd_data");
  WriteShards(data, rows);
  std::vector<Row> flipped = rows;
  for (Row& r : flipped) r.command = "Hard_Left";
  const fs::path data2 = TempDir("nocmd_data2");
  WriteShards(data2, flipped);
  const fs::path model = TempDir("nocmd_model");
  TrainOptions o = TinyTrain(data, model);
  ASSERT_EQ(o.model.ego_tokens, 4);  // the preset's ego encoder is on
  o.prompt.reason = false;
  o.prompt.command = false;
  o.epochs = 3;
  ASSERT_TRUE(Train(o).ok());
  std::ifstream cfg(model / "config.json");
  const auto j = nlohmann::json::parse(cfg);
  EXPECT_EQ(j["model"]["ego_tokens"], 4);
  EXPECT_EQ(j["prompt"]["command"], false);
  const std::vector<double> a = GreedyWaypoints(model, data, "pred.arrow");
  ASSERT_EQ(a.size(), 4u * 24u);
  EXPECT_EQ(a, GreedyWaypoints(model, data2, "pred.arrow"));
  // With the command on, the same flip reaches the model (text and ego one-hot): the
  // predictions of a 3-epoch model change somewhere.
  const fs::path model2 = TempDir("cmd_model");
  TrainOptions o2 = TinyTrain(data, model2);
  o2.prompt.reason = false;
  o2.epochs = 3;
  ASSERT_TRUE(Train(o2).ok());
  EXPECT_NE(GreedyWaypoints(model2, data, "pred2.arrow"), GreedyWaypoints(model2, data2, "pred2.arrow"));
}

// Step 0 starts from the random initialization, whose loss is finite; its update at lr 1e30
// (no warmup) throws the weights to ~1e30, so the forward pass of step 1 (2 steps of one
// micro-batch per epoch: the second micro-batch of the first epoch) overflows.
TEST(Train, NanLossStopsWithStepNamed) {
  const fs::path data = TempDir("nan_data");
  WriteShards(data, FourRows());
  TrainOptions o = TinyTrain(data, TempDir("nan_model"));
  o.lr = 1e30;
  o.warmup_frac = 0;
  o.epochs = 4;
  o.grad_accum = 1;
  auto r = Train(o);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInternal);
  EXPECT_NE(r.status().message().find("non-finite loss"), std::string::npos) << r.status().ToString();
  EXPECT_NE(r.status().message().find("at epoch 1, optimizer step 1, micro-batch 1 (tokens "), std::string::npos)
      << r.status().ToString();
}

// A prompt with reasoning is never cut: the context grows from the preset's to the longest
// example, rounded up to 64 (config.json says so, and predict reads it); a --context that cannot
// hold it, or one that cannot hold even the prompt without reasoning, is an error.
TEST(Train, TheContextIsSizedToTheLongestReasoning) {
  auto rows = FourRows();
  std::string long_reason;
  for (int i = 0; i < 200; ++i) long_reason += "very long reasoning ";
  rows[0].reason = long_reason;
  const fs::path data = TempDir("long_data");
  WriteShards(data, rows);
  TrainOptions o = TinyTrain(data, TempDir("long_model"));
  o.max_steps = 1;
  const int preset = o.model.context;
  auto r = Train(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->truncated_prompts, 0);
  EXPECT_GT(r->longest_sequence, preset);
  const auto dir = ReadModelDir(o.out_dir);
  ASSERT_TRUE(dir.ok()) << dir.status().ToString();
  EXPECT_EQ(dir->model.context, (r->longest_sequence + 63) / 64 * 64);

  o.context_given = true;  // --context: as given, or an error naming the example
  o.model.context = preset;
  o.out_dir = TempDir("long_model2").string();
  auto too_short = Train(o);
  ASSERT_FALSE(too_short.ok());
  EXPECT_NE(too_short.status().message().find("token " + rows[0].token + ": its example is "), std::string::npos)
      << too_short.status().ToString();
  EXPECT_NE(too_short.status().message().find(fmt::format("over the context of {} (--context)", preset)),
            std::string::npos)
      << too_short.status().ToString();
  o.prompt.reason = false;
  o.model.context = 64;  // not even the prompt without reasoning fits
  o.out_dir = TempDir("long_model3").string();
  auto bad = Train(o);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("context"), std::string::npos) << bad.status().ToString();
}

}  // namespace
}  // namespace navidrive::driver
