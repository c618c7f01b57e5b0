// Examples assembled from hand-made shards (dataset.h).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <fmt/format.h>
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

// Rows of `scenes` scenes, `per_scene` rows each (scene-00, scene-01, ...), each with its own text.
std::vector<Row> SceneRows(int scenes, int per_scene) {
  std::vector<Row> rows;
  for (int s = 0; s < scenes; ++s) {
    for (int k = 0; k < per_scene; ++k) {
      const std::string scene = fmt::format("scene-{:02d}", s);
      rows.push_back({fmt::format("tok-{}-{}", s, k), 3.0 + k, "Keep_Straight",
                      fmt::format("reasoning of {} row {}", scene, k), 0.0, scene});
    }
  }
  return rows;
}

std::set<std::string> ScenesIn(const fs::path& clips) {
  PromptOptions p;
  p.reason = false, p.command = false;
  ShardPaths paths;
  paths.clips = clips.string();
  const auto examples = AssembleExamples(paths, p, true);
  EXPECT_TRUE(examples.ok()) << examples.status().ToString();
  std::set<std::string> out;
  if (examples.ok()) {
    for (const Example& e : *examples) out.insert(e.scene_name);
  }
  return out;
}

TEST(Dataset, FoldsScoreEverySceneOutOfFoldOnce) {
  const fs::path dir = TempDir("folds");
  WriteShards(dir, SceneRows(11, 2));
  clip::SceneSplitOptions o;
  o.shards = {(dir / "clips.arrow").string(), (dir / "commands.arrow").string()};
  o.folds = 3;
  std::map<std::string, int> times_val;
  std::vector<size_t> sizes;
  for (int f = 0; f < o.folds; ++f) {
    o.fold = f;
    o.out_dir = (dir / fmt::format("fold{}", f)).string();
    ASSERT_TRUE(clip::SplitByScene(o).ok());
    const auto val = ScenesIn(fs::path(o.out_dir) / "val_clips.arrow");
    const auto train = ScenesIn(fs::path(o.out_dir) / "train_clips.arrow");
    for (const auto& s : val) {
      ++times_val[s];
      EXPECT_EQ(train.count(s), 0u) << s << " on both sides of fold " << f;
    }
    EXPECT_EQ(val.size() + train.size(), 11u);
    sizes.push_back(val.size());
  }
  EXPECT_EQ(times_val.size(), 11u);  // every scene once, 11 = 3 + 4 + 4 in some order
  for (const auto& [scene, n] : times_val) EXPECT_EQ(n, 1) << scene;
  std::sort(sizes.begin(), sizes.end());
  EXPECT_EQ(sizes, (std::vector<size_t>{3, 4, 4}));
  o.fold = 3;
  EXPECT_FALSE(clip::SplitByScene(o).ok());  // no fold 3 of 3
}

TEST(Dataset, ValScenesOfAnotherShardAndRowsWithoutAScene) {
  const fs::path all = TempDir("all"), some = TempDir("some");
  WriteShards(all, SceneRows(5, 2));
  auto chosen = SceneRows(5, 2);
  chosen.erase(chosen.begin() + 4, chosen.end());  // scene-00, scene-01
  WriteShards(some, chosen);
  clip::SceneSplitOptions o;
  o.shards = {(all / "clips.arrow").string()};
  o.out_dir = (all / "out").string();
  o.val_scenes_of = (some / "clips.arrow").string();
  ASSERT_TRUE(clip::SplitByScene(o).ok());
  EXPECT_EQ(ScenesIn(all / "out" / "val_clips.arrow"), (std::set<std::string>{"scene-00", "scene-01"}));
  EXPECT_EQ(ScenesIn(all / "out" / "train_clips.arrow"), (std::set<std::string>{"scene-02", "scene-03", "scene-04"}));
  // a row without a scene is refused, named
  const fs::path blank = TempDir("blank");
  auto rows = SceneRows(3, 1);
  rows[1].scene = "";
  WriteShards(blank, rows);
  o.shards = {(blank / "clips.arrow").string()};
  o.out_dir = (blank / "out").string();
  o.val_scenes_of.clear();
  o.num_val_scenes = 1;
  const Status st = clip::SplitByScene(o);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("row 1 (token tok-1-0) has no scene name"), std::string::npos) << st.ToString();
  EXPECT_FALSE(fs::exists(blank / "out" / "val_clips.arrow"));
}

TEST(Dataset, ReasonFromOtherSceneMovesEveryTextOutOfItsScene) {
  const fs::path dir = TempDir("other");
  WriteShards(dir, SceneRows(4, 3));
  PromptOptions p;
  p.reason_from = ReasonFrom::kOtherScene;
  auto ex = AssembleExamples(PathsIn(dir), p, true);
  ASSERT_TRUE(ex.ok()) << ex.status().ToString();
  std::multiset<std::string> texts, want;
  for (const Row& r : SceneRows(4, 3)) want.insert(r.reason);
  for (const Example& e : *ex) {
    texts.insert(e.reasoning);
    EXPECT_EQ(e.reasoning.find("of " + e.scene_name + " "), std::string::npos) << e.token << ": " << e.reasoning;
  }
  EXPECT_EQ(texts, want);  // the same texts, each used once
  // one scene with more than half the rows: refused, naming it
  auto lopsided = SceneRows(1, 3);
  lopsided.push_back(SceneRows(2, 1)[1]);
  const fs::path lop = TempDir("lopsided");
  WriteShards(lop, lopsided);
  auto bad = AssembleExamples(PathsIn(lop), p, true);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("scene-00"), std::string::npos) << bad.status().ToString();
}

// Reasoning dropout: about p of the texts go, the same rows for the same seed, others for another,
// and the prompts keep everything but the text.
TEST(Dataset, ReasonDropoutEmptiesAShareOfTheTextsChosenByTheSeed) {
  const fs::path dir = TempDir("dropout");
  WriteShards(dir, SceneRows(10, 40));
  const auto full = AssembleExamples(PathsIn(dir), PromptOptions{}, true);
  ASSERT_TRUE(full.ok()) << full.status().ToString();
  auto Dropped = [&](double p, uint64_t seed, int64_t* count) {
    std::vector<Example> ex = *full;
    *count = DropReasons(&ex, p, seed);
    std::vector<bool> gone;
    for (size_t i = 0; i < ex.size(); ++i) {
      EXPECT_TRUE(ex[i].reasoning.empty() || ex[i].reasoning == (*full)[i].reasoning);
      EXPECT_EQ(ex[i].user, (*full)[i].user);
      EXPECT_EQ(ex[i].target, (*full)[i].target);
      gone.push_back(ex[i].reasoning.empty());
    }
    EXPECT_EQ(std::count(gone.begin(), gone.end(), true), *count);
    return gone;
  };
  int64_t a = 0, b = 0, c = 0, none = 0, all = 0;
  const auto first = Dropped(0.5, 7, &a);
  EXPECT_EQ(Dropped(0.5, 7, &b), first);
  EXPECT_NE(Dropped(0.5, 8, &c), first);
  // 400 rows at 0.5: the count is binomial(400, 0.5), within 5 sd (10 each) of 200
  EXPECT_GT(a, 150);
  EXPECT_LT(a, 250);
  Dropped(0.0, 7, &none);
  Dropped(1.0, 7, &all);
  EXPECT_EQ(none, 0);
  EXPECT_EQ(all, 400);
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
