// The model configuration (model_config.h) and its choices' names.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <thread>

#include "driver/driver.h"
#include "driver/data/model_config.h"

namespace navidrive::driver {
namespace {

TEST(ModelConfig, ChoicesParseFromTheirConfigNamesOnly) {
  EXPECT_EQ(*ParseModelKind("lm"), ModelKind::kLm);
  EXPECT_EQ(*ParseModelKind("mlp"), ModelKind::kMlp);
  EXPECT_FALSE(ParseModelKind("LM").ok());
  EXPECT_FALSE(ParseModelKind("gpt").ok());
  EXPECT_STREQ(ModelKindName(ModelKind::kMlp), "mlp");
  EXPECT_STREQ(ModelKindName(ModelKind::kLm), "lm");
  EXPECT_EQ(*ParsePreset("tiny"), Preset::kTiny);
  EXPECT_EQ(*ParsePreset("small"), Preset::kSmall);
  EXPECT_FALSE(ParsePreset("large").ok());
  EXPECT_EQ(*ParseDevice("cuda"), Device::kCuda);
  EXPECT_FALSE(ParseDevice("gpu").ok());
  EXPECT_EQ(*ParseTrainStep("fast"), TrainStep::kFast);
  EXPECT_EQ(*ParseTrainStep("reference"), TrainStep::kReference);
  EXPECT_FALSE(ParseTrainStep("quick").ok());
  EXPECT_STREQ(TrainStepName(TrainStep::kReference), "reference");
  EXPECT_EQ(*ParseReasonFrom("other-scene"), ReasonFrom::kOtherScene);
  EXPECT_EQ(*ParseReasonFrom("own"), ReasonFrom::kOwn);
  EXPECT_FALSE(ParseReasonFrom("shuffled").ok());
  EXPECT_STREQ(ReasonFromName(ReasonFrom::kOtherScene), "other-scene");
}

TEST(ModelConfig, PresetsAndChecks) {
  const ModelConfig tiny = PresetConfig(Preset::kTiny);
  EXPECT_EQ(tiny.d_model, 64);
  EXPECT_EQ(tiny.n_layers, 2);
  EXPECT_EQ(tiny.context, 512);
  EXPECT_EQ(tiny.ego_tokens, 4);
  EXPECT_TRUE(tiny.Check().ok());
  const ModelConfig small = PresetConfig(Preset::kSmall);
  EXPECT_EQ(small.d_model, 256);
  EXPECT_EQ(small.n_layers, 6);
  EXPECT_TRUE(small.Check().ok());
  ModelConfig bad = tiny;
  bad.n_heads = 3;  // 64 is not divisible by 3
  EXPECT_FALSE(bad.Check().ok());
  bad = tiny;
  bad.numbers = NumberTokens::kPieces;
  bad.vocab_size = 300;  // pieces need 260 + 200
  const Status s = bad.Check();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find(">= 460 with --number-tokens pieces"), std::string::npos) << s.ToString();
  EXPECT_EQ(kVisualTokens, 8);
}

TEST(TrainOptions, CheckNamesTheFlag) {
  TrainOptions o;
  EXPECT_NE(o.Check().message().find("--clips"), std::string::npos);
  o.train.clips = "c.arrow";
  o.train.commands = "k.arrow";
  o.train.reasons = "r.arrow";
  o.out_dir = "out";
  EXPECT_TRUE(o.Check().ok()) << o.Check().ToString();
  o.model.kind = ModelKind::kMlp;
  o.init_dir = "m";
  EXPECT_NE(o.Check().message().find("--init needs --model lm"), std::string::npos);
  o.init_dir.clear();
  o.train.commands.clear();
  o.prompt.command = false;
  EXPECT_NE(o.Check().message().find("--model mlp needs --commands"), std::string::npos);
  o.prompt.command = true, o.train.commands = "k.arrow", o.model.kind = ModelKind::kLm;
  ASSERT_TRUE(o.Check().ok()) << o.Check().ToString();
  o.threads = 100000;  // more than any machine's cores: capped at them, with a warning
  EXPECT_TRUE(o.Check().ok()) << o.Check().ToString();
  EXPECT_EQ(TrainThreads(100000), static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
  EXPECT_EQ(TrainThreads(1), 1);
  o.threads = -1;
  EXPECT_NE(o.Check().message().find("--threads must be >= 0"), std::string::npos) << o.Check().ToString();
  o.threads = 0;
  for (const int64_t steps : {0, -2}) {  // 0 trained every step: a limit that limited nothing
    o.max_steps = steps;
    EXPECT_NE(o.Check().message().find("--max-steps must be -1 (all of them) or >= 1"), std::string::npos) << steps;
  }
  o.max_steps = -1;
  o.threads = 0;
  o.prompt.reason_from = ReasonFrom::kOtherScene;
  EXPECT_TRUE(o.Check().ok()) << o.Check().ToString();
  o.prompt.reason = false;  // nothing to move: a flag that would do nothing is refused
  EXPECT_NE(o.Check().message().find("--reason-from other-scene moves the reasoning"), std::string::npos)
      << o.Check().ToString();
  o.prompt.reason = true;
  o.prompt.reason_from = ReasonFrom::kOwn;
  for (const double bad : {-0.1, 1.5, std::nan("")}) {
    o.reason_dropout = bad;
    EXPECT_NE(o.Check().message().find("--reason-dropout must be a probability in [0, 1]"), std::string::npos) << bad;
  }
  o.reason_dropout = 0.5;
  EXPECT_TRUE(o.Check().ok()) << o.Check().ToString();
  o.prompt.reason = false;  // nothing to drop
  EXPECT_NE(o.Check().message().find("give --reason"), std::string::npos) << o.Check().ToString();
  o.reason_dropout = 0;
  PredictOptions p;
  p.model_dir = "m", p.shards.clips = "c", p.out_path = "o";
  EXPECT_TRUE(p.Check().ok());
  p.samples = 3;  // fewer than k = 6
  EXPECT_EQ(p.Check().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace navidrive::driver
