// import-navidrive on every layout the paper released: the Gemini records (no command, scenes
// from a dataroot's keyframes, checked by a brute-force second computation over the tables),
// (x, y) waypoints, other decimals, bad reasoning, and files mixing layouts.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/json_files.h"

#include "clip/row_shards.h"
#include "command/command.h"
#include "command/commands_shard.h"
#include "release/navidrive_jsonl.h"
#include "shard/metadata.h"
#include "shard/reader.h"

namespace navidrive::release {
namespace {

using navidrive::testing::ReadJson;
using navidrive::testing::ReadJsonl;

const std::string kData = "../shared/data";

std::string TempDir(const std::string& name) {
  auto dir = std::filesystem::temp_directory_path() / ("navidrive_release_test_" + std::to_string(::getpid())) / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

// The scene_name column of a clips shard, row by row.
std::vector<std::string> SceneNames(const std::string& clips) {
  auto r = shard::ShardReader::Open(clips);
  EXPECT_TRUE(r.ok());
  auto names = shard::ReadStringColumn(**r, "scene_name");
  EXPECT_TRUE(names.ok());
  std::vector<std::string> out;
  for (const auto& n : *names) out.push_back(n.value_or(""));
  return out;
}

nlohmann::json Params(const std::string& path) {
  auto r = shard::ShardReader::Open(path);
  EXPECT_TRUE(r.ok());
  return nlohmann::json::parse(shard::ShardMetadata::FromSchema((*r)->schema()).params_json);
}

// The CAM_FRONT time in a record's image paths ("...__CAM_FRONT__1532708431012673.jpg").
int64_t CamFrontTime(const nlohmann::json& record) {
  for (const auto& p : record["image_paths"]) {
    const std::string s = p;
    const size_t at = s.find("__CAM_FRONT__");
    if (at != std::string::npos) return std::stoll(s.substr(at + 13));
  }
  return -1;
}

// The 6 s endpoint (x, y) of a record, read from its wp_future text: the last tuple.
std::pair<double, double> Endpoint(const nlohmann::json& record) {
  const std::string fut = record["wp_future"];
  const size_t last = fut.rfind('(');
  return {std::strtod(fut.c_str() + last + 1, nullptr), std::strtod(fut.c_str() + fut.find(',', last) + 1, nullptr)};
}

TEST(Import, GeminiRecordsAllImportWithTheirScenes) {
  const std::string records = kData + "/navidrive-reasons/nuscenes_reasons_gemini_train.jsonl";
  const std::string root = kData + "/nuscenes-traj-train";
  if (!std::filesystem::exists(records) || !std::filesystem::exists(root)) GTEST_SKIP() << "real data absent";
  ImportOptions o;
  o.jsonl_path = records;
  o.out_dir = TempDir("gemini") + "/out";
  o.dataroot = root;
  ImportStats stats;
  const Status st = ImportNavidrive(o, &stats);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(stats.lines, 1311);
  EXPECT_EQ(stats.rows, 1311);
  EXPECT_TRUE(stats.unusable.empty());
  EXPECT_EQ(stats.derived_commands, 1311);
  EXPECT_EQ(stats.scenes, 55);

  // Brute force over the dataroot's tables: the scene of the keyframe nearest each CAM_FRONT time.
  std::map<std::string, std::string> scene_name;
  for (const auto& s : ReadJson(root + "/v1.0-trainval/scene.json")) scene_name[s["token"]] = s["name"];
  std::vector<std::pair<int64_t, std::string>> keyframes;
  for (const auto& s : ReadJson(root + "/v1.0-trainval/sample.json")) {
    keyframes.emplace_back(s["timestamp"].get<int64_t>(), scene_name[s["scene_token"]]);
  }
  const auto released = ReadJsonl(records);
  const std::vector<std::string> ours = SceneNames(o.out_dir + "/clips.arrow");
  ASSERT_EQ(ours.size(), released.size());
  std::map<std::string, int> per_scene;
  for (size_t i = 0; i < released.size(); ++i) {
    const int64_t t = CamFrontTime(released[i]);
    int64_t best = -1;
    std::string scene;
    for (const auto& [kt, name] : keyframes) {
      if (best < 0 || std::llabs(kt - t) < best) best = std::llabs(kt - t), scene = name;
    }
    EXPECT_LT(best, 50000) << "record " << i;
    EXPECT_EQ(ours[i], scene) << "record " << i;
    ++per_scene[ours[i]];
  }
  EXPECT_EQ(per_scene.size(), 55u);
  EXPECT_EQ(per_scene["scene-0208"], 6);  // the data's README: only 6 windows of scene-0208

  // The derived commands are the endpoint rule on the records' own waypoints (the 6 s endpoint).
  auto commands = command::ReadCommands(o.out_dir + "/commands.arrow");
  ASSERT_TRUE(commands.ok()) << commands.status().ToString();
  for (size_t i = 0; i < released.size(); ++i) {
    const auto [x, y] = Endpoint(released[i]);
    EXPECT_EQ(commands->commands[i], command::ClassifyEndpoint(x, y, {})) << "record " << i;
  }
  const nlohmann::json params = Params(o.out_dir + "/commands.arrow");
  EXPECT_EQ(params["command_source"], "endpoint");
  EXPECT_EQ(params["derived_commands"], 1311);
  EXPECT_EQ(params["scenes_from"], "dataroot keyframes");
}

TEST(Import, PastHeadingCommandsForRecordsWithoutOne) {
  const std::string records = kData + "/navidrive-reasons/nuscenes_reasons_gemini_train.jsonl";
  if (!std::filesystem::exists(records)) GTEST_SKIP() << records << " absent";
  ImportOptions o;
  o.jsonl_path = records;
  o.out_dir = TempDir("past") + "/out";
  o.command_source = command::Source::kPastHeading;
  ASSERT_TRUE(ImportNavidrive(o).ok());
  auto commands = command::ReadCommands(o.out_dir + "/commands.arrow");
  ASSERT_TRUE(commands.ok());
  const auto released = ReadJsonl(records);
  int differ_from_endpoint = 0;
  for (size_t i = 0; i < released.size(); ++i) {
    double past[12];
    std::string s = released[i]["wp_past"];
    for (char& c : s) c = (c == '(' || c == ')' || c == ',') ? ' ' : c;
    std::istringstream in(s);
    for (double& v : past) in >> v;
    EXPECT_EQ(commands->commands[i], command::ClassifyPastHeading(past, {})) << "record " << i;
    const auto [x, y] = Endpoint(released[i]);
    differ_from_endpoint += commands->commands[i] != command::ClassifyEndpoint(x, y, {});
  }
  EXPECT_GT(differ_from_endpoint, 0);  // the two rules are not the same rule
  EXPECT_EQ(Params(o.out_dir + "/commands.arrow")["command_source"], "past-heading");
}

// One record of each layout, plus bad reasoning: (x, y, yaw) with 2 decimals and a command;
// (x, y) with 4 decimals and none; and reasons that are empty, a number, or over 64 kB.
std::string Record(const std::string& token, const std::string& waypoints_past, const std::string& waypoints_future,
                   const std::string& extra) {
  return R"({"token": [")" + token + R"("], "wp_past": ")" + waypoints_past + R"(", "wp_future": ")" +
         waypoints_future + R"(", "vel_val": 5.0, "acc_val": [0.1, 0.0], "yr_val": 0.0)" + extra + "}\n";
}

TEST(Import, EveryLayoutRowByRowAndBadReasoningByLine) {
  std::string past3, fut3, past2, fut2;
  for (int i = 0; i < 4; ++i) {
    const double x = -2.5 * (4 - i);
    past3 += (i ? ", " : "") + fmt::format("({:.2f}, 0.00, 0.00)", x);
    past2 += (i ? ", " : "") + fmt::format("({:.4f}, 0.0000)", x);
  }
  for (int i = 0; i < 12; ++i) {
    // Straight for 6 waypoints, then a 90-degree turn to the left: x stays, y grows.
    const double x = i < 6 ? 2.5 * (i + 1) : 15.0, y = i < 6 ? 0.0 : 2.5 * (i - 5);
    fut3 += (i ? ", " : "") + fmt::format("({:.2f}, {:.2f}, 0.00)", x, y);
    fut2 += (i ? ", " : "") + fmt::format("({:.4f}, {:.4f})", x, y);
  }
  const std::string ok = R"(, "reasons": ["Perception: clear road."])";
  const std::string text = Record("a", past3, fut3, R"(, "command": "<Keep_Straight>")" + ok) +
                           Record("b", past2, fut2, ok) + Record("c", past2, fut2, R"(, "reasons": [""])") +
                           Record("d", past2, fut2, R"(, "reasons": 7)") +
                           Record("e", past2, fut2, R"(, "reasons": [")" + std::string(70000, 'x') + R"("])");
  const std::string dir = TempDir("layouts");
  const std::string input = dir + "/in.jsonl";
  std::ofstream(input) << text;

  ImportOptions o;
  o.jsonl_path = input;
  o.out_dir = dir + "/strict";
  ImportStats stats;
  ASSERT_TRUE(ImportNavidrive(o, &stats).ok());
  EXPECT_EQ(stats.rows, 2);
  EXPECT_EQ(stats.unusable["bad reasons"], 3);
  EXPECT_EQ(stats.derived_commands, 1);
  EXPECT_EQ(stats.yaw_from_path, 1);

  o.out_dir = dir + "/skip";
  o.skip_bad_reason = true;
  ASSERT_TRUE(ImportNavidrive(o, &stats).ok());
  EXPECT_EQ(stats.rows, 5);
  EXPECT_EQ(stats.bad_reasons, 3);
  EXPECT_EQ(Params(o.out_dir + "/reasons.arrow")["rows_without_reasoning"], 3);
  auto reasons = clip::ReadReasons(o.out_dir + "/reasons.arrow");
  ASSERT_TRUE(reasons.ok());
  EXPECT_TRUE(reasons->text.values[1].has_value());
  for (int i = 2; i < 5; ++i) EXPECT_FALSE(reasons->text.values[i].has_value()) << i;

  // Row b's yaw, from its path: 0 along the straight part, pi / 2 after the turn (hand values).
  auto r = shard::ShardReader::Open(o.out_dir + "/clips.arrow");
  ASSERT_TRUE(r.ok());
  auto batch = (*r)->ReadBatch(0);
  ASSERT_TRUE(batch.ok());
  auto fut = shard::AsFlatFixedSizeList<double>(batch->column((*r)->ColumnIndex("wp_future").value()), 36).value();
  const double* b = fut.values + 36;
  for (int i = 0; i < 12; ++i) {
    EXPECT_NEAR(b[3 * i + 2], i < 6 ? 0.0 : M_PI / 2, 1e-12) << "waypoint " << i;
    EXPECT_DOUBLE_EQ(b[3 * i], i < 6 ? 2.5 * (i + 1) : 15.0);
  }
  auto commands = command::ReadCommands(o.out_dir + "/commands.arrow");
  ASSERT_TRUE(commands.ok());
  EXPECT_EQ(commands->commands[0], command::Command::kKeepStraight);  // the record's own
  EXPECT_EQ(commands->commands[1], command::Command::kHardLeft);      // endpoint (15, 15)
}

// The tokens of a shard, row by row.
std::vector<std::string> Tokens(const std::string& path) {
  auto r = shard::ShardReader::Open(path);
  EXPECT_TRUE(r.ok());
  auto tokens = shard::ReadStringColumn(**r, "token");
  EXPECT_TRUE(tokens.ok());
  std::vector<std::string> out;
  for (const auto& t : *tokens) out.push_back(t.value_or(""));
  return out;
}

// Four records written as editors and scripts write files: two joined on one line, CR-only and
// CRLF line ends, a byte-order mark. Each record is read once; text after a record that is no
// record is counted unusable, not dropped.
TEST(Import, JoinedLinesLineEndsAndAByteOrderMarkLoseNoRecord) {
  std::string past, fut;
  for (int i = 0; i < 4; ++i) past += (i ? ", " : "") + fmt::format("({:.2f}, 0.00, 0.00)", -2.5 * (4 - i));
  for (int i = 0; i < 12; ++i) fut += (i ? ", " : "") + fmt::format("({:.2f}, 0.00, 0.00)", 2.5 * (i + 1));
  const std::string extra = R"(, "command": "<Keep_Straight>", "reasons": ["Perception: clear road."])";
  std::vector<std::string> recs;
  for (const char* token : {"a", "b", "c", "d"}) {
    std::string r = Record(token, past, fut, extra);
    r.pop_back();  // the newline: each variant puts its own
    recs.push_back(r);
  }
  const std::vector<std::string> all = {"a", "b", "c", "d"};
  const std::map<std::string, std::string> variants = {
      {"joined", recs[0] + recs[1] + "\n" + recs[2] + "\n" + recs[3] + "\n"},
      {"joined_space", recs[0] + " " + recs[1] + "  " + recs[2] + "\n" + recs[3]},
      {"cr", recs[0] + "\r" + recs[1] + "\r" + recs[2] + "\r" + recs[3] + "\r"},
      {"crlf", recs[0] + "\r\n" + recs[1] + "\r\n\r\n" + recs[2] + "\r\n" + recs[3] + "\r\n"},
      {"bom", "\xEF\xBB\xBF" + recs[0] + "\n" + recs[1] + "\n" + recs[2] + "\n" + recs[3] + "\n"},
  };
  const std::string dir = TempDir("line_ends");
  for (const auto& [name, text] : variants) {
    const std::string input = dir + "/" + name + ".jsonl";
    std::ofstream(input, std::ios::binary) << text;
    ImportOptions o;
    o.jsonl_path = input;
    o.out_dir = dir + "/" + name;
    ImportStats stats;
    const Status st = ImportNavidrive(o, &stats);
    ASSERT_TRUE(st.ok()) << name << ": " << st.ToString();
    EXPECT_EQ(stats.lines, 4) << name;
    EXPECT_EQ(stats.rows, 4) << name;
    EXPECT_EQ(Tokens(o.out_dir + "/clips.arrow"), all) << name;
  }
  // A record followed by text that is none: the text is an unusable record of its own.
  const std::string input = dir + "/trailing.jsonl";
  std::ofstream(input, std::ios::binary) << recs[0] + " trailing\n" + recs[1] + "\n";
  ImportOptions o;
  o.jsonl_path = input;
  o.out_dir = dir + "/trailing";
  ImportStats stats;
  ASSERT_TRUE(ImportNavidrive(o, &stats).ok());
  EXPECT_EQ(stats.lines, 3);
  EXPECT_EQ(stats.rows, 2);
  EXPECT_EQ(stats.unusable["malformed JSON"], 1);
}

// A line past --max-line-bytes is counted unusable with its line, not parsed; the others import.
TEST(Import, AnOverlongLineIsCountedNotParsed) {
  std::string past, fut;
  for (int i = 0; i < 4; ++i) past += (i ? ", " : "") + fmt::format("({:.2f}, 0.00, 0.00)", -2.5 * (4 - i));
  for (int i = 0; i < 12; ++i) fut += (i ? ", " : "") + fmt::format("({:.2f}, 0.00, 0.00)", 2.5 * (i + 1));
  const std::string extra = R"(, "command": "<Keep_Straight>", "reasons": [")" + std::string(3000, 'r') + R"("])";
  const std::string dir = TempDir("long_line");
  ImportOptions o;
  o.jsonl_path = dir + "/in.jsonl";
  o.out_dir = dir + "/out";
  o.max_line_bytes = 2000;
  const std::string ok = R"(, "command": "<Keep_Straight>", "reasons": ["Perception: clear road."])";
  std::ofstream(o.jsonl_path) << Record("a", past, fut, ok) << Record("b", past, fut, extra);
  ImportStats stats;
  ASSERT_TRUE(ImportNavidrive(o, &stats).ok());
  EXPECT_EQ(stats.lines, 2);
  EXPECT_EQ(stats.rows, 1);
  EXPECT_EQ(stats.unusable["line over --max-line-bytes"], 1);
}

// A token that is there but empty is named as such, not as a missing field.
TEST(Import, AnEmptyTokenIsNotAMissingOne) {
  std::string past, fut;
  for (int i = 0; i < 4; ++i) past += (i ? ", " : "") + fmt::format("({:.2f}, 0.00, 0.00)", -2.5 * (4 - i));
  for (int i = 0; i < 12; ++i) fut += (i ? ", " : "") + fmt::format("({:.2f}, 0.00, 0.00)", 2.5 * (i + 1));
  const std::string extra = R"(, "command": "<Keep_Straight>", "reasons": ["Perception: clear road."])";
  const std::string dir = TempDir("empty_token");
  ImportOptions o;
  o.jsonl_path = dir + "/in.jsonl";
  o.out_dir = dir + "/out";
  std::ofstream(o.jsonl_path) << Record("", past, fut, extra) << Record("b", past, fut, extra);
  ImportStats stats;
  ASSERT_TRUE(ImportNavidrive(o, &stats).ok());
  EXPECT_EQ(stats.rows, 1);
  EXPECT_EQ(stats.unusable["malformed token"], 1);
  EXPECT_EQ(stats.unusable.count("missing token"), 0u);
}

// A finite but absurd value is no record: a speed of 1e300 m/s or a 500 m teleport between two
// waypoints is counted unusable with its line, the bounds as given.
TEST(Import, ImplausibleSpeedsAndStepsAreCountedUnusable) {
  std::string past, fut, jump;
  for (int i = 0; i < 4; ++i) past += (i ? ", " : "") + fmt::format("({:.2f}, 0.00, 0.00)", -2.5 * (4 - i));
  for (int i = 0; i < 12; ++i) {
    fut += (i ? ", " : "") + fmt::format("({:.2f}, 0.00, 0.00)", 2.5 * (i + 1));
    jump += (i ? ", " : "") + fmt::format("({:.2f}, 0.00, 0.00)", 2.5 * (i + 1) + (i >= 6 ? 500.0 : 0.0));
  }
  const std::string ok = R"(, "command": "<Keep_Straight>", "reasons": ["Perception: clear road."])";
  std::string fast = Record("fast", past, fut, ok);
  const std::string slow_vel = "\"vel_val\": 5.0";
  fast.replace(fast.find(slow_vel), slow_vel.size(), "\"vel_val\": 1e300");
  const std::string dir = TempDir("implausible");
  ImportOptions o;
  o.jsonl_path = dir + "/in.jsonl";
  o.out_dir = dir + "/out";
  std::ofstream(o.jsonl_path) << Record("a", past, fut, ok) << fast << Record("jump", past, jump, ok);
  ImportStats stats;
  ASSERT_TRUE(ImportNavidrive(o, &stats).ok());
  EXPECT_EQ(stats.lines, 3);
  EXPECT_EQ(stats.rows, 1);
  EXPECT_EQ(stats.unusable["implausible values"], 2);
  // The bounds are the user's: under 4 m/s, the records' 5 m/s is implausible too.
  o.out_dir = dir + "/slow";
  o.plausible.max_speed_mps = 4;
  std::ofstream(o.jsonl_path) << Record("a", past, fut, ok) << Record("b", past, fut, ok);
  const Status none = ImportNavidrive(o);
  EXPECT_EQ(none.code(), StatusCode::kInvalidData);
  EXPECT_NE(none.message().find("no usable rows out of 2 (implausible values: 2)"), std::string::npos) << none.message();
}

}  // namespace
}  // namespace navidrive::release

namespace navidrive::release {
namespace {

// The released mini records through import and export: every record's action_past and
// action_future come back as the file wrote them (the paper's 4-decimal text).
TEST(Import, ActionsPastAndFutureRoundTripThroughExport) {
  const std::string records = kData + "/navidrive-reasons/nuscenes_reasons_mini_Qwen_8B.jsonl";
  if (!std::filesystem::exists(records)) GTEST_SKIP() << records << " absent";
  const std::string dir = TempDir("round_trip");
  ImportOptions io;
  io.jsonl_path = records;
  io.out_dir = dir + "/imported";
  ASSERT_TRUE(ImportNavidrive(io).ok());
  ExportOptions eo;
  eo.clips_path = io.out_dir + "/clips.arrow";
  eo.actions_path = io.out_dir + "/actions.arrow";
  eo.out_path = dir + "/back.jsonl";
  ASSERT_TRUE(ExportNavidrive(eo).ok());
  std::map<std::string, nlohmann::json> source;
  for (const auto& r : ReadJsonl(records)) source[r["token"].is_array() ? r["token"][0] : r["token"]] = r;
  const auto back = ReadJsonl(eo.out_path);
  ASSERT_EQ(back.size(), 195u);
  for (const auto& b : back) {
    const nlohmann::json& s = source.at(b["token"].is_array() ? b["token"][0] : b["token"]);
    EXPECT_EQ(b["action_past"], s["action_past"]) << b["token"];
    EXPECT_EQ(b["action_future"], s["action_future"]) << b["token"];
  }
}

}  // namespace
}  // namespace navidrive::release
