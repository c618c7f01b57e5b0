// The shared-prefix decoder (sampler.h) against the reference decoder, which runs the model's own
// forward pass (BlockImpl::forward) with every row's keys / values repeated: the same texts, and
// log-probs that differ only in their last bits. Both of its prompt paths are covered: a few rows
// per prompt (--k 6: the prompt attention in its own loops) and many (--samples 48: batched
// products), with the prompts of a batch left-padded to different lengths and without padding.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "driver/driver.h"
#include "shard/reader.h"
#include "driver_fixture.h"

namespace navidrive::driver {
namespace {

using namespace navidrive::shard;
using namespace navidrive::driver::testing;
namespace fs = std::filesystem;

struct Candidates {
  std::vector<std::string> texts;
  std::vector<double> logprobs;
};

Candidates Read(const std::string& path) {
  auto r = ShardReader::Open(path).value();
  Candidates c;
  for (int64_t i = 0; i < r->num_batches(); ++i) {
    auto b = r->ReadBatch(i).value();
    auto l = AsList(b.column(r->ColumnIndex("candidate_logprob").value())).value();
    auto t = AsList(b.column(r->ColumnIndex("candidate_text").value())).value();
    auto lv = AsNumeric<double>(*l.child).value();
    auto tv = AsString(*t.child).value();
    for (int64_t j = 0; j < lv.length; ++j) c.logprobs.push_back(lv[j]);
    for (int64_t j = 0; j < tv.length; ++j) c.texts.emplace_back(tv[j]);
  }
  return c;
}

Candidates Decode(const fs::path& model, const fs::path& data, Decoder decoder, int k, int samples, int batch) {
  PredictOptions p;
  p.model_dir = model.string();
  p.shards = PathsIn(data);
  p.out_path = (model / ("pred_" + std::to_string(static_cast<int>(decoder)) + "_" + std::to_string(samples) + "_" +
                         std::to_string(batch) + ".arrow"))
                   .string();
  p.k = k;
  p.samples = samples;
  p.batch_size = batch;
  p.decoder = decoder;
  p.temperature = 1.0;
  p.top_p = 1.0;
  auto s = Predict(p);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return s.ok() ? Read(p.out_path) : Candidates{};
}

TEST(SharedPrefix, DecodesWhatTheReferenceDecoderDecodes) {
  const fs::path data = TempDir("decoder_data"), model = TempDir("decoder_model");
  // prompts of different lengths, so that a batch of several is left-padded
  std::vector<Row> rows = FourRows();
  rows[1].reason = "Perception: clear.";
  rows[2].reason += " Reasoning: the bend tightens after the crossing, so slow down before it and keep right.";
  WriteShards(data, rows);
  TrainOptions o = TinyTrain(data, model);
  o.max_steps = 3;
  ASSERT_TRUE(Train(o).ok());
  struct Case {
    int k, samples, batch;
  };
  for (const Case c : {Case{6, 0, 4}, Case{6, 0, 1}, Case{3, 48, 2}, Case{3, 48, 1}}) {
    const Candidates ref = Decode(model, data, Decoder::kReference, c.k, c.samples, c.batch);
    const Candidates shared = Decode(model, data, Decoder::kSharedPrefix, c.k, c.samples, c.batch);
    const std::string at = "k " + std::to_string(c.k) + ", samples " + std::to_string(c.samples) + ", batch " +
                           std::to_string(c.batch);
    ASSERT_EQ(ref.texts.size(), 4u * static_cast<size_t>(c.k)) << at;
    EXPECT_EQ(shared.texts, ref.texts) << at;
    ASSERT_EQ(shared.logprobs.size(), ref.logprobs.size()) << at;
    for (size_t i = 0; i < ref.logprobs.size(); ++i) {
      EXPECT_NEAR(shared.logprobs[i], ref.logprobs[i], 1e-3 + 1e-5 * std::abs(ref.logprobs[i])) << at << " candidate " << i;
    }
  }
}

}  // namespace
}  // namespace navidrive::driver
