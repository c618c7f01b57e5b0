// Value attacks: inputs that parse but whose numbers are wrong. Each must end in an error that
// names the token (or row), or in a row marked invalid, never in a shard that looks fine.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>

#include <nlohmann/json.hpp>

#include "common/json_files.h"

#include "common/clips_shard.h"
#include "tool_run.h"

namespace navidrive::robustness {
namespace {

using navidrive::testing::ReadJson;
using navidrive::testing::ReadJsonl;

void WriteJson(const std::string& path, const nlohmann::json& j) { std::ofstream(path) << j.dump(); }

// A dataroot whose `table` row `row_of(table rows)` gets `field` = `value`; returns that row's token.
class SliceAttack : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = TestDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    MakeDataroot(dir_ + "/dataroot");
  }
  std::string Table(const std::string& name) const { return dir_ + "/dataroot/v1.0-mini/" + name + ".json"; }

  // The ego pose of a keyframe in the middle of the scene (one that every slice reads).
  std::string KeyframeEgoPose() const {
    const nlohmann::json sd = ReadJson(Table("sample_data"));
    std::vector<std::string> keyframe_poses;
    for (const auto& row : sd) {
      if (row["is_key_frame"].get<bool>()) keyframe_poses.push_back(row["ego_pose_token"]);
    }
    return keyframe_poses.at(keyframe_poses.size() / 2);
  }

  // Sets `field` of the row with `token` in `table`.
  void SetField(const std::string& table, const std::string& token, const std::string& field,
                const nlohmann::json& value) {
    nlohmann::json rows = ReadJson(Table(table));
    for (auto& row : rows) {
      if (row["token"] == token) row[field] = value;
    }
    WriteJson(Table(table), rows);
  }

  ToolRun Slice() const {
    return RunTool("nusc-slice", "-q --dataroot " + dir_ + "/dataroot --version v1.0-mini --out " + dir_ + "/clips.arrow");
  }

  std::string dir_;
};

void ExpectRefused(const ToolRun& run, const std::string& token, const std::string& why) {
  EXPECT_EQ(run.exit_code, 1) << run.err;
  EXPECT_NE(run.err.find(token), std::string::npos) << run.err;
  EXPECT_NE(run.err.find(why), std::string::npos) << run.err;
}

TEST_F(SliceAttack, ZeroEgoRotationIsRefusedWithItsToken) {
  const std::string token = KeyframeEgoPose();
  SetField("ego_pose", token, "rotation", {0, 0, 0, 0});
  ExpectRefused(Slice(), token, "not a unit quaternion");
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/clips.arrow"));
}

TEST_F(SliceAttack, TinyEgoRotationIsRefusedWithItsToken) {
  const std::string token = KeyframeEgoPose();
  SetField("ego_pose", token, "rotation", {1e-300, 0, 0, 0});
  ExpectRefused(Slice(), token, "not a unit quaternion");
}

TEST_F(SliceAttack, ZeroAnnotationRotationIsRefusedWithItsToken) {
  const nlohmann::json anns = ReadJson(Table("sample_annotation"));
  ASSERT_FALSE(anns.empty());
  const std::string token = anns[anns.size() / 2]["token"];
  SetField("sample_annotation", token, "rotation", {0, 0, 0, 0});
  ExpectRefused(Slice(), token, "not a unit quaternion");
}

TEST_F(SliceAttack, FarTranslationIsRefusedWithItsToken) {
  const std::string token = KeyframeEgoPose();
  SetField("ego_pose", token, "translation", {1e300, 0, 0});
  ExpectRefused(Slice(), token, "beyond the 1000000 m");
}

TEST_F(SliceAttack, SlightlyNonUnitRotationsAreNormalized) {
  ASSERT_EQ(Slice().exit_code, 0);
  const std::string reference = dir_ + "/reference.arrow";
  std::filesystem::rename(dir_ + "/clips.arrow", reference);
  // Every ego rotation 0.05 % long: within the tolerance, the slice is the same clips.
  nlohmann::json poses = ReadJson(Table("ego_pose"));
  for (auto& row : poses) {
    for (auto& q : row["rotation"]) q = q.get<double>() * 1.0005;
  }
  WriteJson(Table("ego_pose"), poses);
  const ToolRun run = Slice();
  ASSERT_EQ(run.exit_code, 0) << run.err;
  // ego_pose_world keeps the rotation as the table holds it: 0.05 % of at most 1 differs.
  const ToolRun diff = RunTool("shard", "diff " + reference + " " + dir_ + "/clips.arrow --abs-tol 1e-3");
  EXPECT_EQ(diff.exit_code, 0) << diff.out << diff.err;
}

TEST_F(SliceAttack, NonUnitRotationBeyondTheToleranceIsRefused) {
  const std::string token = KeyframeEgoPose();
  SetField("ego_pose", token, "rotation", {0.5, 0, 0, 0});
  ExpectRefused(Slice(), token, "norm 0.5");
}

TEST_F(SliceAttack, MissingOptionalTablesAreNamedInAWarning) {
  for (const char* table : {"sample_annotation", "log"}) {
    std::filesystem::remove(Table(table));
    const ToolRun run = Slice();
    EXPECT_EQ(run.exit_code, 0) << run.err;
    EXPECT_NE(run.err.find(std::string(table) + ".json: optional nuScenes table not found"), std::string::npos)
        << run.err;
  }
}

TEST_F(SliceAttack, DanglingFirstSampleTokenIsRefused) {
  const nlohmann::json scenes = ReadJson(Table("scene"));
  const std::string scene = scenes[0]["token"];
  SetField("scene", scene, "first_sample_token", "0123456789abcdef0123456789abcdef");
  ExpectRefused(Slice(), "0123456789abcdef0123456789abcdef", "first_sample_token");
}

// Clips shards written by hand (not through the slicer, which refuses them now): row 1 gets
// `value` in every wp_future entry and `token1` as its token.
std::string ClipsWith(const std::string& dir, double value, const std::string& token1 = "tok1") {
  std::vector<test_common::ClipsShardRow> rows(3);
  for (size_t r = 0; r < rows.size(); ++r) {
    rows[r].token = "tok" + std::to_string(r);
    for (int k = 0; k < 12; ++k) rows[r].wp_future[3 * k] = 2.0 * (k + 1);
    for (int k = 0; k < 4; ++k) rows[r].wp_past[3 * k] = -2.0 * (4 - k);
    rows[r].speed_mps = 4;
  }
  rows[1].wp_future.fill(value);
  rows[1].token = token1;
  const std::string path = dir + "/clips.arrow";
  test_common::ClipsShardColumns columns;
  columns.agents = false;
  EXPECT_TRUE(test_common::WriteClipsShard(path, rows, columns).ok());
  return path;
}

// A run that fails writes nothing: nusc-slice whose --navidrive-jsonl is a directory (refused
// before the clips are sliced), import-paper whose --clips-out cannot be written (refused before
// --out is).
TEST_F(SliceAttack, FailedRunsLeaveNoOutput) {
  std::filesystem::create_directories(dir_ + "/records");
  const ToolRun slice = RunTool("nusc-slice", "-q --dataroot " + dir_ + "/dataroot --version v1.0-mini --out " + dir_ +
                                                  "/clips.arrow --navidrive-jsonl " + dir_ + "/records");
  EXPECT_EQ(slice.exit_code, 1) << slice.err;
  EXPECT_NE(slice.err.find(dir_ + "/records: is a directory"), std::string::npos) << slice.err;
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/clips.arrow")) << "the failed run left its clips shard";

  std::string waypoints = "[";
  for (int k = 0; k < 12; ++k) waypoints += (k ? ", " : "") + ("[" + std::to_string(k + 1) + ", 0]");
  waypoints += "]";
  std::ofstream(dir_ + "/paper.jsonl") << R"({"token": "t0", "predicted_output": )" << waypoints << "}\n";
  const ToolRun paper = RunTool("eval-l2", "-q import-paper " + dir_ + "/paper.jsonl --out " + dir_ + "/p.arrow --clips-out " +
                                               dir_ + "/c.arrow");
  EXPECT_EQ(paper.exit_code, 1) << paper.err;
  EXPECT_NE(paper.err.find("--clips-out needs gt_waypoints"), std::string::npos) << paper.err;
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/p.arrow")) << "the failed run left its --out";
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/c.arrow"));
}

TEST(ActionFitAttack, AbsurdWaypointsAreCountedInvalid) {
  const std::string dir = TestDir("actionfit_far");
  const std::string clips = ClipsWith(dir, 1e300);
  const ToolRun run = RunTool("action-fit", "--clips " + clips + " --out " + dir + "/actions.arrow");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.err.find("1 invalid"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("tok1"), std::string::npos) << run.err;
  EXPECT_EQ(run.err.find("e+305"), std::string::npos) << run.err;  // no absurd round trip reported
  const ToolRun head = RunTool("shard", "head -n 3 " + dir + "/actions.arrow");
  EXPECT_NE(head.out.find("invalid_input"), std::string::npos) << head.out;
}

// A CAN speed of 1e300 m/s gave a round-trip ADE of 2.7e297 m with exit 0: the clip is an invalid
// input now, named with its row and the bound.
TEST(ActionFitAttack, AnImplausibleSpeedIsCountedInvalid) {
  const std::string dir = TestDir("actionfit_fast");
  std::vector<test_common::ClipsShardRow> rows(3);
  for (size_t r = 0; r < rows.size(); ++r) {
    rows[r].token = "tok" + std::to_string(r);
    for (int k = 0; k < 12; ++k) rows[r].wp_future[3 * k] = 2.0 * (k + 1);
    for (int k = 0; k < 4; ++k) rows[r].wp_past[3 * k] = -2.0 * (4 - k);
    rows[r].speed_mps = 4;
  }
  rows[1].speed_mps = 1e300;
  test_common::ClipsShardColumns columns;
  columns.agents = false;
  ASSERT_TRUE(test_common::WriteClipsShard(dir + "/clips.arrow", rows, columns).ok());
  const ToolRun run = RunTool("action-fit", "--clips " + dir + "/clips.arrow --out " + dir + "/actions.arrow");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.err.find("row 1 (token tok1): clips row 1: speed 1e+300 m/s is beyond 100 m/s"), std::string::npos)
      << run.err;
  EXPECT_EQ(run.err.find("e+29"), std::string::npos) << run.err;  // no absurd round trip reported
}

TEST(CommandLabelerAttack, NanRowIsAnErrorNamingRowAndToken) {
  const std::string dir = TestDir("labeler_nan");
  const std::string clips = ClipsWith(dir, std::numeric_limits<double>::quiet_NaN());
  const ToolRun run = RunTool("command-labeler", "--clips " + clips + " --out " + dir + "/commands.arrow");
  EXPECT_EQ(run.exit_code, 1) << run.err;
  EXPECT_NE(run.err.find("row 1 (token tok1)"), std::string::npos) << run.err;
  EXPECT_FALSE(std::filesystem::exists(dir + "/commands.arrow"));
}

TEST(CommandLabelerAttack, FarEndpointIsAnError) {
  const std::string dir = TestDir("labeler_far");
  const std::string clips = ClipsWith(dir, 1e300);
  const ToolRun run = RunTool("command-labeler", "--clips " + clips + " --out " + dir + "/commands.arrow");
  EXPECT_EQ(run.exit_code, 1) << run.err;
  EXPECT_NE(run.err.find("token tok1"), std::string::npos) << run.err;
}

TEST(ShardToolAttack, ValidateNamesANanInADeclaredFloatColumn) {
  const std::string dir = TestDir("validate_nan");
  const std::string clips = ClipsWith(dir, std::numeric_limits<double>::quiet_NaN());
  const ToolRun run = RunTool("shard", "validate " + clips);
  EXPECT_EQ(run.exit_code, 1) << run.out << run.err;
  EXPECT_NE(run.err.find("row 1, column 'wp_future'"), std::string::npos) << run.err;
}

const std::string kBadUtf8 = "tok\xff\xc3";  // a stray byte, then a truncated two-byte sequence

TEST(ShardToolAttack, JsonLinesRefuseInvalidUtf8NamingRowAndColumn) {
  const std::string dir = TestDir("cat_utf8");
  const std::string clips = ClipsWith(dir, 1.0, kBadUtf8);
  for (const std::string sub : {"cat --format jsonl ", "head ", "cat --format csv "}) {
    const ToolRun run = RunTool("shard", sub + clips);
    EXPECT_EQ(run.exit_code, 1) << sub << run.out;
    EXPECT_NE(run.err.find("column 'token': row 1 is not valid UTF-8"), std::string::npos) << sub << run.err;
    // Nothing that is not JSON was printed before the refusal.
    for (size_t p = 0, e; (e = run.out.find('\n', p)) != std::string::npos; p = e + 1) {
      if (sub.find("jsonl") != std::string::npos || sub == "head ") {
        EXPECT_TRUE(nlohmann::json::accept(run.out.substr(p, e - p))) << run.out.substr(p, e - p);
      }
    }
  }
  const ToolRun concat = RunTool("shard", "cat --out " + dir + "/joined.arrow " + clips);
  EXPECT_EQ(concat.exit_code, 1);
  EXPECT_FALSE(std::filesystem::exists(dir + "/joined.arrow"));
}

TEST(ToolAttack, ReadersRefuseAnInvalidUtf8Token) {
  const std::string dir = TestDir("tools_utf8");
  const std::string clips = ClipsWith(dir, 1.0, kBadUtf8);
  for (const std::string tool : {"command-labeler", "action-fit"}) {
    const ToolRun run = RunTool(tool, "--clips " + clips + " --out " + dir + "/out.arrow");
    EXPECT_EQ(run.exit_code, 1) << tool << run.err;
    EXPECT_NE(run.err.find("not valid UTF-8"), std::string::npos) << tool << run.err;
    EXPECT_FALSE(std::filesystem::exists(dir + "/out.arrow")) << tool;
  }
}

TEST(ShardToolAttack, CatOutWithLimitOrOffsetIsRefused) {
  const std::string dir = TestDir("cat_limit");
  const std::string clips = ClipsWith(dir, 1.0);
  for (const std::string select : {"--limit 1", "--offset 1"}) {
    const ToolRun run = RunTool("shard", "cat " + select + " --out " + dir + "/part.arrow " + clips);
    EXPECT_EQ(run.exit_code, 2) << select << run.err;
    EXPECT_NE(run.err.find("--out writes every row"), std::string::npos) << run.err;
    EXPECT_FALSE(std::filesystem::exists(dir + "/part.arrow")) << select;
  }
}

TEST(ShardToolAttack, UnionJoinsRunsAndRefusesSharedTokens) {
  const std::string dir = TestDir("union");
  std::filesystem::create_directories(dir + "/a");
  std::filesystem::create_directories(dir + "/b");
  const std::string a = ClipsWith(dir + "/a", 1.0, "a1");
  const std::string b = ClipsWith(dir + "/b", 2.0, "b1");  // tok0 and tok2 in both
  const ToolRun shared = RunTool("shard", "cat --union --out " + dir + "/ab.arrow " + a + " " + b);
  EXPECT_EQ(shared.exit_code, 1);
  EXPECT_NE(shared.err.find("token tok0 is in both"), std::string::npos) << shared.err;
  EXPECT_FALSE(std::filesystem::exists(dir + "/ab.arrow"));
  std::filesystem::rename(a, dir + "/a.arrow");
  // A shard of another run (another producer) with tokens of its own.
  std::vector<test_common::ClipsShardRow> rows(2);
  rows[0].token = "c0", rows[1].token = "c1";
  test_common::ClipsShardColumns columns;
  columns.agents = false;
  columns.producer = "another-run";
  ASSERT_TRUE(test_common::WriteClipsShard(dir + "/c.arrow", rows, columns).ok());
  const ToolRun plain = RunTool("shard", "cat --out " + dir + "/ac.arrow " + dir + "/a.arrow " + dir + "/c.arrow");
  EXPECT_EQ(plain.exit_code, 1);  // runs differ: plain cat still refuses
  const ToolRun joined = RunTool("shard", "cat --union --out " + dir + "/ac.arrow " + dir + "/a.arrow " + dir + "/c.arrow");
  ASSERT_EQ(joined.exit_code, 0) << joined.err;
  const ToolRun schema = RunTool("shard", "schema " + dir + "/ac.arrow");
  EXPECT_NE(schema.out.find("navidrive.union_sources"), std::string::npos) << schema.out;
  EXPECT_NE(schema.out.find("another-run"), std::string::npos) << schema.out;
  const ToolRun head = RunTool("shard", "head -n 10 " + dir + "/ac.arrow");
  EXPECT_EQ(std::count(head.out.begin(), head.out.end(), '\n'), 5) << head.out;
}

// Runs whose clips carry different optional columns (nusc-slice's against import-navidrive's):
// --union refuses them and names --common-columns, which keeps the columns both have (the first
// file's order), logs the others, and refuses without --union.
TEST(ShardToolAttack, UnionWithCommonColumnsKeepsTheSharedOnes) {
  const std::string dir = TestDir("union_common");
  std::filesystem::create_directories(dir);
  std::vector<test_common::ClipsShardRow> rows(2);
  rows[0].token = "p0", rows[1].token = "p1";
  test_common::ClipsShardColumns full;
  full.image_paths = true, full.keyframe_times = true;  // and agents
  ASSERT_TRUE(test_common::WriteClipsShard(dir + "/full.arrow", rows, full).ok());
  rows[0].token = "r0", rows[1].token = "r1";
  test_common::ClipsShardColumns few;
  few.agents = false, few.producer = "import";
  ASSERT_TRUE(test_common::WriteClipsShard(dir + "/few.arrow", rows, few).ok());
  const std::string files = dir + "/full.arrow " + dir + "/few.arrow";
  const ToolRun plain = RunTool("shard", "cat --union --out " + dir + "/u.arrow " + files);
  EXPECT_EQ(plain.exit_code, 1);
  EXPECT_NE(plain.err.find("--common-columns keeps the columns both have"), std::string::npos) << plain.err;
  EXPECT_FALSE(std::filesystem::exists(dir + "/u.arrow"));
  const ToolRun alone = RunTool("shard", "cat --common-columns --out " + dir + "/u.arrow " + files);
  EXPECT_EQ(alone.exit_code, 2);
  EXPECT_NE(alone.err.find("add --union"), std::string::npos) << alone.err;
  const ToolRun joined = RunTool("shard", "cat --union --common-columns --out " + dir + "/u.arrow " + files);
  ASSERT_EQ(joined.exit_code, 0) << joined.err;
  EXPECT_NE(joined.err.find("columns left out: image_paths (" + dir + "/few.arrow lacks it)"), std::string::npos)
      << joined.err;
  const ToolRun schema = RunTool("shard", "schema " + dir + "/u.arrow");
  EXPECT_EQ(schema.out.find("image_paths"), std::string::npos) << schema.out;
  EXPECT_EQ(schema.out.find("agents"), std::string::npos) << schema.out;
  EXPECT_NE(schema.out.find("wp_future"), std::string::npos) << schema.out;
  const ToolRun head = RunTool("shard", "head -n 10 " + dir + "/u.arrow");
  for (const char* token : {"\"p0\"", "\"p1\"", "\"r0\"", "\"r1\""}) {
    EXPECT_NE(head.out.find(token), std::string::npos) << token << head.out;
  }
}

// shard cat --out of one file twice would write every row twice under one token: refused, naming
// the token and both files. A flag of the other mode (printing / writing) is a usage error.
TEST(ShardToolAttack, CatRefusesRepeatedTokensAndFlagsOfTheOtherMode) {
  const std::string dir = TestDir("cat_twice");
  std::filesystem::create_directories(dir);
  const std::string clips = ClipsWith(dir, 1.0);
  const ToolRun twice = RunTool("shard", "cat --out " + dir + "/m.arrow " + clips + " " + clips);
  EXPECT_EQ(twice.exit_code, 1) << twice.err;
  EXPECT_NE(twice.err.find("token tok0 is in both " + clips + " and " + clips), std::string::npos) << twice.err;
  EXPECT_FALSE(std::filesystem::exists(dir + "/m.arrow"));
  const std::vector<std::pair<std::string, std::string>> misuse = {
      {"cat --format csv --out " + dir + "/m.arrow " + clips, "--format chooses how rows are printed"},
      {"cat --union " + clips, "--union applies to the shard --out writes"},
      {"cat --compression zstd " + clips, "--compression applies to the shard --out writes"},
      {"cat --batch-rows 2 " + clips, "--batch-rows applies to the shard --out writes"},
      {"cat --limit -2 " + clips, "--limit must be -1 (all rows) or >= 0, not -2"},
  };
  for (const auto& [args, message] : misuse) {
    const ToolRun run = RunTool("shard", args);
    EXPECT_EQ(run.exit_code, 2) << args << ": " << run.err;
    EXPECT_NE(run.err.find(message), std::string::npos) << args << ": " << run.err;
    EXPECT_TRUE(run.out.empty()) << args << ": printed rows";
  }
  EXPECT_FALSE(std::filesystem::exists(dir + "/m.arrow"));
}

// A flag that does not apply to the chosen mode, or a value out of its range, is a usage error
// (exit 2) that names the flag, never silently ignored.
TEST(ToolAttack, FlagsOfAnotherModeAndValuesOutOfRangeAreUsageErrors) {
  const std::string dir = TestDir("flags_of_another_mode");
  const std::string clips = ClipsWith(dir, 1.0);
  ASSERT_EQ(RunTool("command-labeler", "-q --clips " + clips + " --out " + dir + "/k.arrow").exit_code, 0);
  const std::string k = dir + "/k.arrow", train = "train --model mlp --clips " + clips + " --commands " + k;
  const std::vector<std::pair<std::string, std::pair<std::string, std::string>>> attacks = {
      {"driver-sft", {train + " --target actions --actions " + k + " --out " + dir + "/m1",
                      "--target actions is the LM's"}},
      {"driver-sft", {train + " --reason --reasons " + k + " --out " + dir + "/m2", "--reason puts reasoning"}},
      {"driver-sft", {"predict --model " + dir + "/m0 --clips " + clips + " --select clusters --out " + dir + "/p.arrow",
                      "--select clusters chooses candidates from --samples"}},
      {"navi-gen", {"--clips " + clips + " --samples 0 --out " + dir + "/r.arrow",
                    "--samples is a flag of --backend openai; this run's backend is grounded"}},
      {"navi-gen", {"--clips " + clips + " --concurrency -3 --out " + dir + "/r.arrow", "--concurrency is a flag of"}},
      {"navi-gen", {"--clips " + clips + " --backend openai --model m --max-image-bytes -1 --out " + dir + "/r.arrow",
                    "--max-image-bytes -1: expected >= 1"}},
      {"navi-gen", {"--clips " + clips + " --backend openai --model m --seed -5 --out " + dir + "/r.arrow",
                    "--seed -5: expected -1 (none sent) or >= 0"}},
      {"eval-l2", {"--clips " + clips + " --predictions " + clips + " --name '' --out " + dir + "/rep",
                   "--name '': a model's name"}},
      {"navi-stage", {"--manifest " + dir + "/m.json --in " + clips + " --out " + dir + "/./clips.arrow -- true",
                      "is the same file as --in"}},
  };
  for (const auto& [tool, attack] : attacks) {
    const ToolRun run = RunTool(tool, attack.first);
    EXPECT_EQ(run.exit_code, 2) << tool << " " << attack.first << ": " << run.err;
    EXPECT_NE(run.err.find(attack.second), std::string::npos) << tool << " " << attack.first << ": " << run.err;
  }
  for (const char* out : {"m1", "m2", "p.arrow", "r.arrow", "rep"}) EXPECT_FALSE(std::filesystem::exists(dir + "/" + out)) << out;
  // A shard of another kind as --predictions: said what it is, not only which column it lacks.
  const ToolRun kind = RunTool("eval-l2", "--clips " + clips + " --predictions " + k + " --out " + dir + "/rep");
  EXPECT_EQ(kind.exit_code, 1) << kind.err;
  EXPECT_NE(kind.err.find(k + ": is a commands shard, not a predictions shard"), std::string::npos) << kind.err;
}

// A speed of 1e300 m/s was scored: the cv and ca_yr baselines printed "—" for every figure with
// no word of why. The clip is excluded from them now, under its reason, and the others score.
TEST(EvalAttack, AnImplausibleSpeedIsExcludedFromTheBaselinesSayingWhy) {
  const std::string dir = TestDir("eval_implausible_speed");
  std::vector<test_common::ClipsShardRow> rows(3);
  for (size_t r = 0; r < rows.size(); ++r) {
    rows[r].token = "tok" + std::to_string(r);
    for (int k = 0; k < 12; ++k) rows[r].wp_future[3 * k] = 2.0 * (k + 1);
    for (int k = 0; k < 4; ++k) rows[r].wp_past[3 * k] = -2.0 * (4 - k);
    rows[r].speed_mps = 4;
  }
  rows[1].speed_mps = 1e300;
  test_common::ClipsShardColumns columns;
  columns.agents = false;
  ASSERT_TRUE(test_common::WriteClipsShard(dir + "/clips.arrow", rows, columns).ok());
  const ToolRun run = RunTool("eval-l2", "--clips " + dir + "/clips.arrow --baseline cv --no-figures --out " + dir + "/rep");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.err.find("baseline cv: excluded 1 clips: ego_state_implausible"), std::string::npos) << run.err;
  const nlohmann::json metrics = ReadJson(dir + "/rep/metrics.json");
  EXPECT_NE(metrics.dump().find("\"n\":2"), std::string::npos) << metrics.dump();
}

}  // namespace
}  // namespace navidrive::robustness
