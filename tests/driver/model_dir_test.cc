// A model directory (model/model_dir.h): config.json and the checkpoint tied to it.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "driver/driver.h"
#include "driver/model/model_dir.h"
#include "util/file.h"
#include "util/version.h"
#include "driver_fixture.h"
#include "shard/reader.h"

namespace navidrive::driver {
namespace {

using namespace navidrive::shard;
using namespace navidrive::driver::testing;
namespace fs = std::filesystem;

TEST(Checkpoint, CorruptOrMismatchedIsAnError) {
  const fs::path data = TempDir("ckpt_data");
  WriteShards(data, FourRows());
  const fs::path model = TempDir("ckpt_model");
  TrainOptions o = TinyTrain(data, model);
  o.epochs = 1;
  ASSERT_TRUE(Train(o).ok());
  PredictOptions p;
  p.model_dir = model.string();
  p.shards = PathsIn(data);
  p.out_path = (model / "pred.arrow").string();
  p.k = 1;
  // config edited after training: fingerprint mismatch
  const fs::path cfg = model / "config.json";
  const std::string text = ReadFileToString(cfg.string()).value();
  auto j = nlohmann::json::parse(text);
  j["model"]["n_layers"] = 3;
  ASSERT_TRUE(WriteFileAtomic(cfg.string(), j.dump(2) + "\n").ok());
  auto r = Predict(p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("another model"), std::string::npos) << r.status().ToString();
  ASSERT_TRUE(WriteFileAtomic(cfg.string(), text).ok());
  // truncated weights
  const fs::path pt = model / "model.pt";
  const auto size = fs::file_size(pt);
  fs::resize_file(pt, size / 2);
  r = Predict(p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("corrupt"), std::string::npos) << r.status().ToString();
}


// config.json's bytes are the weights' fingerprint: key order, spelling and the constant
// visual_tokens stay as every earlier version wrote them.
TEST(ModelDir, ConfigJsonBytesAndRoundTrip) {
  ModelConfig m = PresetConfig(Preset::kTiny);
  m.kind = ModelKind::kMlp;
  m.numbers = NumberTokens::kDigits;
  m.vocab_size = 401;
  PromptOptions p;
  p.reason = false;
  p.target = Target::kActions;
  const std::string want = std::string("{\n  \"format\": \"navidrive-driver\",\n  \"format_version\": 1,\n") +
                           "  \"producer_version\": \"" + kVersion + "\",\n" +
                           R"(  "model": {
    "kind": "mlp",
    "preset": "tiny",
    "vocab_size": 401,
    "numbers": "digits",
    "d_model": 64,
    "n_layers": 2,
    "n_heads": 2,
    "d_ff": 256,
    "context": 512,
    "image": false,
    "image_h": 64,
    "image_w": 128,
    "visual_tokens": 8,
    "ego_tokens": 4,
    "mlp_hidden": 256,
    "mlp_layers": 3
  },
  "prompt": {
    "reason": false,
    "command": true,
    "image": false,
    "target": "actions"
  },
  "tokenizer_hash": "abc"
}
)";
  const std::string text = ConfigJson(m, p, "abc");
  EXPECT_EQ(text, want);
  ModelConfig back;
  PromptOptions pback;
  std::string hash;
  ASSERT_TRUE(ParseConfigJson("config.json", text, &back, &pback, &hash).ok());
  EXPECT_EQ(ConfigJson(back, pback, hash), text);
  EXPECT_EQ(pback.reason_from, ReasonFrom::kOwn);  // not written when it is the default
  PromptOptions other = p;
  other.reason_from = ReasonFrom::kOtherScene;
  const std::string other_text = ConfigJson(m, other, "abc");
  EXPECT_NE(other_text.find(R"("reason_from": "other-scene")"), std::string::npos) << other_text;
  ASSERT_TRUE(ParseConfigJson("config.json", other_text, &back, &pback, &hash).ok());
  EXPECT_EQ(pback.reason_from, ReasonFrom::kOtherScene);
  // configs written before the pieces mode and the ego encoder: digits, no ego tokens
  auto j = nlohmann::json::parse(text);
  j["model"].erase("numbers");
  j["model"].erase("ego_tokens");
  ASSERT_TRUE(ParseConfigJson("old.json", j.dump(2), &back, &pback, &hash).ok());
  EXPECT_EQ(back.numbers, NumberTokens::kDigits);
  EXPECT_EQ(back.ego_tokens, 0);
  // the encoder makes 8 visual tokens; a config that says otherwise was not written by it
  j["model"]["visual_tokens"] = 16;
  const Status bad = ParseConfigJson("edited.json", j.dump(2), &back, &pback, &hash);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("edited.json: visual_tokens is 16"), std::string::npos) << bad.ToString();
  j["model"]["visual_tokens"] = 8;
  j["model"]["kind"] = "rnn";
  EXPECT_EQ(ParseConfigJson("edited.json", j.dump(2), &back, &pback, &hash).code(), StatusCode::kInvalidData);
}

}  // namespace
}  // namespace navidrive::driver
