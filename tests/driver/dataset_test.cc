// Examples assembled from hand-made shards (dataset.h).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "driver/data/dataset.h"
#include "driver/data/grammar.h"
#include "clip/scene_split.h"
#include "driver_fixture.h"
#include "shard/reader.h"

namespace navidrive::driver {
namespace {

using namespace navidrive::shard;
using namespace navidrive::driver::testing;
namespace fs = std::filesystem;

TEST(Dataset, PromptSwitchesAndTargetText) {
  const fs::path dir = TempDir("dataset");
  WriteShards(dir, FourRows());
  PromptOptions on;
  auto ex = AssembleExamples(PathsIn(dir), on, true);
  ASSERT_TRUE(ex.ok()) << ex.status().ToString();
  ASSERT_EQ(ex->size(), 4u);
  const Example& b = (*ex)[1];
  EXPECT_EQ(b.token, "tok-b");
  EXPECT_EQ(b.reasoning, "Perception: a bend to the left. Action: steer left.");
  EXPECT_NE(b.user.find("Command: Slight_Left."), std::string::npos);
  EXPECT_NE(b.user.find("speed 5.00 m/s"), std::string::npos);
  EXPECT_NE(b.user.find("(-10.00, 0.00, 0.00), (-7.50, 0.00, 0.00)"), std::string::npos);
  EXPECT_EQ(b.target.substr(0, 28), "(2.50, 0.26), (5.00, 0.51), ");
  PromptOptions off;
  off.reason = false;
  off.command = false;
  ShardPaths only_clips;
  only_clips.clips = PathsIn(dir).clips;
  auto ex2 = AssembleExamples(only_clips, off, true);
  ASSERT_TRUE(ex2.ok()) << ex2.status().ToString();
  EXPECT_TRUE((*ex2)[1].reasoning.empty());
  EXPECT_EQ((*ex2)[1].user.find("Command"), std::string::npos);
  // chat export
  const std::string jsonl = (dir / "chat.jsonl").string();
  ASSERT_TRUE(WriteChatJsonl(*ex, jsonl).ok());
  std::ifstream in(jsonl);
  std::string line;
  int lines = 0;
  while (std::getline(in, line)) {
    auto j = nlohmann::json::parse(line);
    EXPECT_EQ(j["messages"].size(), 3u);
    EXPECT_EQ(j["messages"][2]["role"], "assistant");
    if (lines == 1) {
      EXPECT_EQ(j["messages"][2]["content"], b.target);
    }
    ++lines;
  }
  EXPECT_EQ(lines, 4);
}

TEST(Dataset, BadInputIsAnError) {
  const fs::path dir = TempDir("bad");
  auto rows = FourRows();
  WriteShards(dir, rows, false, {"tok-a", "tok-b", "tok-x", "tok-d"});
  PromptOptions p;
  auto r = AssembleExamples(PathsIn(dir), p, true);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("row 2"), std::string::npos) << r.status().ToString();
  EXPECT_NE(r.status().message().find("tok-x"), std::string::npos);
  const fs::path good = TempDir("good");
  WriteShards(good, rows);
  ShardPaths missing = PathsIn(good);
  missing.reasons = (good / "nope.arrow").string();
  EXPECT_EQ(AssembleExamples(missing, p, true).status().code(), StatusCode::kNotFound);
  const fs::path empty = TempDir("empty");
  WriteShards(empty, {});
  EXPECT_FALSE(AssembleExamples(PathsIn(empty), p, true).ok());
  ShardPaths no_cmd = PathsIn(dir);
  no_cmd.commands.clear();
  EXPECT_EQ(AssembleExamples(no_cmd, p, true).status().code(), StatusCode::kInvalidArgument);
}

TEST(Dataset, SplitByScenePartitionsRowAlignedShards) {
  const fs::path dir = TempDir("split");
  WriteShards(dir, FourRows());  // rows alternate scene-0, scene-1
  clip::SceneSplitOptions o;
  o.shards = {(dir / "clips.arrow").string(), (dir / "commands.arrow").string()};
  o.out_dir = (dir / "out").string();
  o.num_val_scenes = 1;
  ASSERT_TRUE(clip::SplitByScene(o).ok());
  ShardPaths tr, va;
  tr.clips = (dir / "out" / "train_clips.arrow").string();
  tr.commands = (dir / "out" / "train_commands.arrow").string();
  va.clips = (dir / "out" / "val_clips.arrow").string();
  va.commands = (dir / "out" / "val_commands.arrow").string();
  PromptOptions p;
  p.reason = false;
  auto t = AssembleExamples(tr, p, true);
  auto v = AssembleExamples(va, p, true);
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  ASSERT_EQ(t->size(), 2u);
  ASSERT_EQ(v->size(), 2u);
  EXPECT_EQ((*t)[0].scene_name, (*t)[1].scene_name);
  EXPECT_NE((*t)[0].scene_name, (*v)[0].scene_name);
  o.num_val_scenes = 2;  // all scenes: nothing left to train on
  EXPECT_FALSE(clip::SplitByScene(o).ok());
}

TEST(SharedData, ReleasedMiniRecordsAssembleAndExport) {
  const std::string jsonl = "../shared/data/navidrive-reasons/nuscenes_reasons_mini_Qwen_8B.jsonl";
  const char* bin = std::getenv("NAVIDRIVE_BIN");
  if (!fs::exists(jsonl) || bin == nullptr) GTEST_SKIP() << "../shared/data/navidrive-reasons or NAVIDRIVE_BIN absent";
  const fs::path dir = TempDir("mini");
  const std::string cmd = std::string(bin) + "/nusc-slice import-navidrive " + jsonl + " --out " + dir.string() + " -q";
  if (!fs::exists(std::string(bin) + "/nusc-slice")) GTEST_SKIP() << "nusc-slice not built";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  ShardPaths p = PathsIn(dir);
  p.actions = (dir / "actions.arrow").string();
  PromptOptions opt;
  opt.target = Target::kActions;
  auto ex = AssembleExamples(p, opt, true);
  ASSERT_TRUE(ex.ok()) << ex.status().ToString();
  EXPECT_EQ(ex->size(), 195u);
  int with_reason = 0;
  for (const auto& e : *ex) {
    with_reason += e.reasoning.find("Perception") != std::string::npos;
    EXPECT_TRUE(ParsePairs(e.target, 2, 3).has_value()) << e.target;
  }
  EXPECT_EQ(with_reason, 195);
}

}  // namespace
}  // namespace navidrive::driver
