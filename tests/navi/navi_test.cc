// Grounded, replay, prompts, images, sections and score — everything of navi-gen but HTTP.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <fstream>
#include <set>
#include <string_view>

#include <nlohmann/json.hpp>

#include "release/navidrive_jsonl.h"
#include "navi/generate.h"
#include "navi/grounded.h"
#include "navi/image.h"
#include "navi/prompt.h"
#include "navi/registry.h"
#include "navi/replay.h"
#include "navi/score.h"
#include "navi/sections.h"
#include "shard/declared.h"
#include "shard/inspect.h"
#include "shard/reader.h"
#include "test_clips.h"
#include "util/file.h"

namespace navidrive::navi {
namespace {

using testing::MakeAgent;
using testing::ReadColumn;
using testing::StraightClip;

const std::string kReasons = "../shared/data/navidrive-reasons";

TEST(Sections, ReleasedLayoutAndMarkdown) {
  const Sections s = ParseSections(
      "Perception: A car ahead.\nIt is red.\n\nAction: Stop.\n\nReasoning: The light is red.");
  ASSERT_TRUE(s.complete());
  EXPECT_EQ(*s.perception, "A car ahead.\nIt is red.");
  EXPECT_EQ(*s.action, "Stop.");
  EXPECT_EQ(*s.reasoning, "The light is red.");
  const Sections m = ParseSections("**Perception:** clear road\n## Action\nKeep straight.\n3. Reasoning - nothing ahead");
  ASSERT_TRUE(m.complete()) << m.MissingNames();
  EXPECT_EQ(*m.perception, "clear road");
  EXPECT_EQ(*m.action, "Keep straight.");
  EXPECT_EQ(*m.reasoning, "nothing ahead");
  const Sections partial = ParseSections("Perception: fog\nActionable items: none\nAction:   \n");
  EXPECT_FALSE(partial.complete());
  EXPECT_EQ(*partial.perception, "fog\nActionable items: none");
  EXPECT_EQ(partial.MissingNames(), "Action, Reasoning");  // an empty section counts as absent
  EXPECT_EQ(ParseSections("no sections at all").MissingNames(), "Perception, Action, Reasoning");
}

TEST(Grounded, Directions) {
  EXPECT_EQ(DirectionName(10, 0), "ahead");
  EXPECT_EQ(DirectionName(10, 10), "front-left");
  EXPECT_EQ(DirectionName(0, 10), "left");
  EXPECT_EQ(DirectionName(-10, 10), "rear-left");
  EXPECT_EQ(DirectionName(-10, 0.5), "behind");
  EXPECT_EQ(DirectionName(-10, -10), "rear-right");
  EXPECT_EQ(DirectionName(0, -10), "right");
  EXPECT_EQ(DirectionName(10, -10), "front-right");
  EXPECT_EQ(AgentKind("human.pedestrian.construction_worker"), "pedestrian");
  EXPECT_EQ(AgentKind("vehicle.bus.rigid"), "bus");
  EXPECT_EQ(AgentKind("movable_object.trafficcone"), "traffic cone");
}

TEST(Grounded, StopsBehindStoppedLeadVehicle) {
  ClipInput c = StraightClip("t0", 6.0);
  c.command = command::Command::kKeepStraight;
  c.agents = {MakeAgent(0, "ped", "human.pedestrian.adult", 6, -8), MakeAgent(0, "car", "vehicle.car", 12, 0.3),
              MakeAgent(1, "ped", "human.pedestrian.adult", 6, -7.3), MakeAgent(1, "car", "vehicle.car", 12, 0.3)};
  const GroundedReply r = RunGrounded(c);
  EXPECT_EQ(r.perception,
            "The ego vehicle is driving at 6.0 m/s (22 km/h) at a steady speed, heading straight. Nearby: a moving "
            "pedestrian front-right at 10 m, crossing from right to left at 1.4 m/s; a stopped car ahead at 12 m, in "
            "the ego's path.");
  EXPECT_EQ(r.action, "Slow down and stop behind the stopped car ahead at 12 m, keeping a safe gap.");
  EXPECT_EQ(r.reasoning,
            "The car ahead in the ego's lane is stationary 12 m away, so the ego cannot continue at 6.0 m/s and must "
            "come to a stop behind it; the route command (Keep_Straight) resumes once it moves.");
  EXPECT_EQ(r.text, "Perception: " + r.perception + "\n\nAction: " + r.action + "\n\nReasoning: " + r.reasoning);
  EXPECT_EQ(ClassifyAction(r.action), Intent::kStopSlow);
}

TEST(Grounded, StopsForPedestrianAheadEvenWhenTurning) {
  ClipInput c = StraightClip("t1", 4.0);
  c.command = command::Command::kHardLeft;
  c.accel_mps2 = {-1.5, 0};
  c.agents = {MakeAgent(0, "p", "human.pedestrian.adult", 8, 1), MakeAgent(1, "p", "human.pedestrian.adult", 8, 1.6)};
  const GroundedReply r = RunGrounded(c);
  EXPECT_EQ(r.action,
            "Stop and yield to the pedestrian ahead at 8 m; proceed only once the path is clear, then turn left as the "
            "route requires.");
  EXPECT_EQ(r.perception,
            "The ego vehicle is driving at 4.0 m/s (14 km/h), braking at 1.5 m/s^2, heading straight. Nearby: a moving "
            "pedestrian ahead at 8 m, crossing from right to left at 1.2 m/s, in the ego's path.");
  EXPECT_EQ(ClassifyAction(r.action), Intent::kStopSlow);
}

TEST(Grounded, TurnsAsCommandedAndFollowsMovingLead) {
  ClipInput turn = StraightClip("t2", 5.0, 9.0);
  turn.command = command::Command::kHardLeft;
  turn.yaw_rate_rps = 0.2;
  const GroundedReply t = RunGrounded(turn);
  EXPECT_EQ(t.perception,
            "The ego vehicle is driving at 5.0 m/s (18 km/h) at a steady speed, turning left (yaw rate 0.20 rad/s). No "
            "road users are annotated nearby.");
  EXPECT_EQ(t.action, "Turn left at a moderate speed.");
  EXPECT_EQ(t.reasoning, "The route command is to turn left and the ego is already turning left; no road user blocks the path.");
  EXPECT_EQ(ClassifyAction(t.action), Intent::kLeft);

  ClipInput follow = StraightClip("t3", 8.0);
  follow.command = command::Command::kKeepStraight;
  follow.agents = {MakeAgent(0, "lead", "vehicle.car", 15, 0), MakeAgent(1, "lead", "vehicle.car", 17, 0),
                   MakeAgent(0, "cone", "movable_object.trafficcone", 5, 4)};
  const GroundedReply f = RunGrounded(follow);
  EXPECT_EQ(f.action, "Keep straight and follow the car ahead at 15 m at a safe distance, matching its speed.");
  EXPECT_EQ(f.perception,
            "The ego vehicle is driving at 8.0 m/s (29 km/h) at a steady speed, heading straight. Nearby: a moving car "
            "ahead at 15 m, travelling the same way at 4.0 m/s, in the ego's path. 1 static obstacle (barriers, cones) "
            "nearby.");
  EXPECT_EQ(ClassifyAction(f.action), Intent::kKeep);

  ClipInput stop = StraightClip("t4", 0.1);
  stop.command = command::Command::kDecelerateStop;
  EXPECT_EQ(RunGrounded(stop).action, "Remain stopped and wait until it is appropriate to move.");
}

// nusc-synth --traffic-lights annotates the signal head at the stop line (right kerb): red means
// stop whatever the route command says; green, go on; a light behind the ego or on a side road
// decides nothing and is not mentioned.
TEST(Grounded, StopsAtARedLightAheadAndDrivesOnAtGreen) {
  ClipInput red = StraightClip("t5", 9.0);
  red.command = command::Command::kKeepStraight;
  red.agents = {MakeAgent(0, "tl", "static_object.traffic_light.red", 40, -4.5),
                MakeAgent(1, "tl", "static_object.traffic_light.red", 40, -4.5)};
  const GroundedReply r = RunGrounded(red);
  EXPECT_EQ(r.perception,
            "The ego vehicle is driving at 9.0 m/s (32 km/h) at a steady speed, heading straight. The traffic light "
            "ahead is red, 40 m away. No road users are annotated nearby.");
  EXPECT_EQ(r.action, "Decelerate and stop at the red traffic light ahead at 40 m, before the stop line.");
  EXPECT_EQ(r.reasoning,
            "The traffic light ahead is red, 40 m away: at 9.0 m/s the ego must start braking to stop before the "
            "line, whatever the route command (Keep_Straight).");
  EXPECT_EQ(ClassifyAction(r.action), Intent::kStopSlow);

  ClipInput waiting = red;
  waiting.speed_mps = 0.0;
  waiting.agents = {MakeAgent(0, "tl", "static_object.traffic_light.red", 3, -4.5)};
  EXPECT_EQ(RunGrounded(waiting).action, "Remain stopped at the red traffic light 5 m ahead until it turns green.");

  ClipInput green = red;
  green.agents = {MakeAgent(0, "tl", "static_object.traffic_light.green", 30, -4.5)};
  const GroundedReply g = RunGrounded(green);
  EXPECT_EQ(g.action, "Proceed through the green traffic light ahead at 30 m at a steady speed.");
  EXPECT_EQ(g.reasoning,
            "The traffic light ahead is green, so the ego keeps its right of way and need not brake; the route "
            "command is to keep straight.");
  EXPECT_EQ(ClassifyAction(g.action), Intent::kKeep);

  for (const auto& [x, y] : {std::pair{-10.0, -4.5}, std::pair{30.0, 12.0}, std::pair{95.0, -4.5}}) {
    ClipInput other = red;
    other.agents = {MakeAgent(0, "tl", "static_object.traffic_light.red", x, y)};
    const GroundedReply o = RunGrounded(other);
    EXPECT_EQ(o.action, "Keep straight and maintain a steady speed.") << x << ", " << y;
    EXPECT_EQ(o.perception.find("traffic light"), std::string::npos) << o.perception;
  }
}

TEST(Score, ClassifiesActionsByEarliestCue) {
  EXPECT_EQ(ClassifyAction("Maintain current speed and continue driving straight ahead."), Intent::kKeep);
  EXPECT_EQ(ClassifyAction("Begin to decelerate further and prepare to stop at the stop line. If safe, signal left."),
            Intent::kStopSlow);
  EXPECT_EQ(ClassifyAction("Turn right at the junction, then slow down."), Intent::kRight);
  EXPECT_EQ(ClassifyAction("Bear slightly left to pass the parked van."), Intent::kLeft);
  EXPECT_EQ(ClassifyAction("Make a left turn once the oncoming car has passed."), Intent::kLeft);
  EXPECT_EQ(ClassifyAction("Come to a complete stop before the crosswalk."), Intent::kStopSlow);
  EXPECT_EQ(ClassifyAction("Look around."), Intent::kUnknown);
  EXPECT_EQ(ClassifyAction("Keep an eye on the leftover debris."), Intent::kUnknown);  // no "keep" or "left" cue
  EXPECT_EQ(IntentOfCommand(command::Command::kSlightRight), Intent::kRight);
  EXPECT_EQ(IntentOfCommand(command::Command::kDecelerateStop), Intent::kStopSlow);
}

TEST(Prompt, RendersEgoStateCommandAndCameraOrder) {
  ClipInput c = StraightClip("tok", 5.0);
  c.accel_mps2 = {-0.86, 0.05};
  c.yaw_rate_rps = -0.02;
  c.command = command::Command::kSlightRight;
  auto r = RenderPrompt(PromptTemplates::Embedded(), c);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const std::string user = r->user_before_images + r->user_after_images;
  EXPECT_NE(user.find("5.00 m/s (18.0 km/h)"), std::string::npos) << user;
  EXPECT_NE(user.find("-0.86 m/s^2 forward, 0.05 m/s^2 to the left"), std::string::npos) << user;
  EXPECT_NE(user.find("-0.020 rad/s"), std::string::npos) << user;
  EXPECT_NE(user.find("bear slightly right (Slight_Right)"), std::string::npos) << user;
  EXPECT_NE(user.find("(t = -2.0 s: x = -10.00 m, y = 0.00 m, yaw = 0.00 rad)"), std::string::npos) << user;
  EXPECT_NE(r->user_before_images.find("CAM_FRONT_LEFT, CAM_FRONT, CAM_FRONT_RIGHT, CAM_BACK_RIGHT, CAM_BACK, CAM_BACK_LEFT"),
            std::string::npos);
  const std::vector<std::string> want = {"CAM_FRONT_LEFT", "CAM_FRONT", "CAM_FRONT_RIGHT",
                                         "CAM_BACK_RIGHT", "CAM_BACK",  "CAM_BACK_LEFT"};
  EXPECT_EQ(r->camera_names, want);
  for (size_t i = 0; i < want.size(); ++i) EXPECT_EQ(r->image_paths[i], "samples/" + want[i] + "/tok.jpg");
  EXPECT_EQ(r->system.find("{{"), std::string::npos);

  PromptTemplates bad{"sys", "{{speed}} {{images}}", "test"};
  EXPECT_FALSE(bad.Validate().ok());
  EXPECT_NE(bad.Validate().message().find("{{speed}}"), std::string::npos);
}

TEST(Image, ResizesReencodesAndReportsBadFiles) {
  const std::string dir = testing::TempDir("image");
  cv::Mat big(900, 1600, CV_8UC3, cv::Scalar(10, 200, 30));
  ASSERT_TRUE(cv::imwrite(dir + "/a.jpg", big));
  ImageEncodeOptions o;
  o.max_side = 320;
  o.jpeg_quality = 70;
  auto e = EncodeImageFile(dir + "/a.jpg", o);
  ASSERT_TRUE(e.ok()) << e.status().ToString();
  EXPECT_EQ(e->width, 320);
  EXPECT_EQ(e->height, 180);
  EXPECT_EQ(e->source_width, 1600);
  const cv::Mat back = cv::imdecode(cv::Mat(1, static_cast<int>(e->jpeg.size()), CV_8UC1, e->jpeg.data()), cv::IMREAD_COLOR);
  EXPECT_EQ(back.cols, 320);
  EXPECT_EQ(JpegDataUri("ab").rfind("data:image/jpeg;base64,YWI=", 0), 0u);
  EXPECT_EQ(Base64Encode("foobar"), "Zm9vYmFy");
  EXPECT_EQ(Base64Encode("fooba"), "Zm9vYmE=");
  EXPECT_EQ(Base64Encode("foob"), "Zm9vYg==");

  auto missing = EncodeImageFile(dir + "/none.jpg", o);
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("none.jpg"), std::string::npos);
  ASSERT_TRUE(WriteFileAtomic(dir + "/junk.jpg", "not a jpeg at all").ok());
  auto junk = EncodeImageFile(dir + "/junk.jpg", o);
  EXPECT_EQ(junk.status().code(), StatusCode::kInvalidData);
  o.max_file_bytes = 100;
  auto oversized = EncodeImageFile(dir + "/a.jpg", o);
  EXPECT_NE(oversized.status().message().find("byte limit"), std::string::npos);
  std::filesystem::remove_all(dir);
}

// A clip whose speed is NaN gets no reasoning but an error saying why (never "driving at nan
// m/s"); the other clips are written as usual.
TEST(Generate, GroundedRowWithANanSpeedSaysWhyInsteadOfReasoning) {
  const std::string dir = testing::TempDir("grounded_nan");
  ClipInput ok = StraightClip("ok", 5.0);
  ClipInput nan = StraightClip("nan", 5.0);
  nan.speed_mps = std::nan("");
  testing::WriteClips(dir + "/clips.arrow", {ok, nan});
  NaviGenOptions o;
  o.clips_path = dir + "/clips.arrow";
  o.out_path = dir + "/reasons.arrow";
  NaviGenStats stats;
  ASSERT_TRUE(RunNaviGen(o, &stats).ok());
  EXPECT_EQ(stats.rows_with_error, 1);
  const auto text = ReadColumn(o.out_path, "text");
  const auto error = ReadColumn(o.out_path, "error");
  ASSERT_EQ(text.size(), 2u);
  EXPECT_TRUE(text[0].has_value());
  EXPECT_FALSE(text[1].has_value());
  ASSERT_TRUE(error[1].has_value());
  EXPECT_EQ(error[1]->rfind("ego state not finite (speed nan", 0), 0u) << *error[1];
}

TEST(Generate, GroundedShardColumnsMetadataAndShardsMergeByteForByte) {
  const std::string dir = testing::TempDir("grounded");
  std::vector<ClipInput> clips;
  for (int i = 0; i < 7; ++i) {
    ClipInput c = StraightClip("tok" + std::to_string(i), 3.0 + i, i % 3 == 0 ? 8.0 : 0.0);
    c.agents = {MakeAgent(0, "car", "vehicle.car", 10 + i, 0.2), MakeAgent(1, "car", "vehicle.car", 10 + i, 0.2)};
    clips.push_back(c);
  }
  testing::WriteClips(dir + "/clips.arrow", clips);
  NaviGenOptions o;
  o.clips_path = dir + "/clips.arrow";
  o.out_path = dir + "/reasons.arrow";
  NaviGenStats stats;
  ASSERT_TRUE(RunNaviGen(o, &stats).ok());
  EXPECT_EQ(stats.rows, 7);
  EXPECT_EQ(stats.rows_with_error, 0);
  auto reader = std::move(shard::ShardReader::Open(o.out_path)).value();
  EXPECT_TRUE(shard::CheckDeclared(reader->schema(), o.out_path, "reasons").ok());
  const auto meta = shard::ShardMetadata::FromSchema(reader->schema());
  EXPECT_EQ(meta.producer, "navi-gen");
  EXPECT_NE(meta.params_json.find("\"backend\":\"grounded\""), std::string::npos) << meta.params_json;
  EXPECT_EQ(ReadColumn(o.out_path, "backend")[0], "grounded");
  const auto tokens = ReadColumn(o.out_path, "token");
  ASSERT_EQ(tokens.size(), 7u);
  EXPECT_EQ(*tokens[6], "tok6");
  // tok0: 3 m/s, the endpoint at y = 8 -> Hard_Left; the car 10 m ahead is stopped -> stop first.
  EXPECT_EQ(*ReadColumn(o.out_path, "action")[0],
            "Slow down and stop behind the stopped car ahead at 10 m, keeping a safe gap, then turn left as the route "
            "requires.");
  EXPECT_FALSE(ReadColumn(o.out_path, "error")[0].has_value());

  std::vector<std::string> parts;
  for (int i = 0; i < 3; ++i) {
    NaviGenOptions p = o;
    p.shard = {i, 3};
    p.out_path = dir + "/part" + std::to_string(i) + ".arrow";
    ASSERT_TRUE(RunNaviGen(p).ok());
    parts.push_back(p.out_path);
  }
  ASSERT_TRUE(shard::ConcatShards(parts, dir + "/merged.arrow", {}).ok());
  EXPECT_EQ(*ReadFileToString(dir + "/merged.arrow"), *ReadFileToString(o.out_path));
  std::filesystem::remove_all(dir);
}

// --backend none: every row a null text and no error, the run a success (the grounded and replay
// backends fail a run where no row gets text), the shard a declared reasons shard.
TEST(Generate, NoneBackendWritesANullTextOnEveryRowAndSucceeds) {
  const std::string dir = testing::TempDir("none");
  std::vector<ClipInput> clips;
  for (int i = 0; i < 4; ++i) clips.push_back(StraightClip("tok" + std::to_string(i), 3.0 + i, 0.0));
  testing::WriteClips(dir + "/clips.arrow", clips);
  NaviGenOptions o;
  o.clips_path = dir + "/clips.arrow";
  o.out_path = dir + "/reasons.arrow";
  o.backend = Backend::kNone;
  NaviGenStats stats;
  const Status st = RunNaviGen(o, &stats);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(stats.rows, 4);
  EXPECT_EQ(stats.rows_with_text, 0);
  EXPECT_EQ(stats.rows_with_error, 0);
  auto reader = std::move(shard::ShardReader::Open(o.out_path)).value();
  EXPECT_TRUE(shard::CheckDeclared(reader->schema(), o.out_path, "reasons").ok());
  EXPECT_NE(shard::ShardMetadata::FromSchema(reader->schema()).params_json.find("\"backend\":\"none\""),
            std::string::npos);
  const auto tokens = ReadColumn(o.out_path, "token");
  ASSERT_EQ(tokens.size(), 4u);
  EXPECT_EQ(*tokens[3], "tok3");
  for (const char* column : {"text", "perception", "action", "reasoning", "error"}) {
    for (const auto& v : ReadColumn(o.out_path, column)) EXPECT_FALSE(v.has_value()) << column;
  }
  std::filesystem::remove_all(dir);
}

TEST(Replay, ReleasedRecordsByTokenWithReportOfMissing) {
  const std::string jsonl = kReasons + "/nuscenes_reasons_mini_Qwen_8B.jsonl";
  if (!std::filesystem::exists(jsonl)) GTEST_SKIP() << jsonl << " absent (no ../shared/data)";
  auto table = LoadReplay(jsonl);
  ASSERT_TRUE(table.ok()) << table.status().ToString();
  EXPECT_EQ(table->text_by_token.size(), 195u);
  EXPECT_TRUE(table->unusable.empty());
  const std::string& first = table->text_by_token.at("ebce5a3b3484446580028d6538e69a81");
  EXPECT_EQ(first.rfind("Perception: The vehicle is in an urban environment with construction fencing", 0), 0u);

  const std::string dir = testing::TempDir("replay");
  release::ImportOptions imp;
  imp.jsonl_path = jsonl;
  imp.out_dir = dir;
  ASSERT_TRUE(release::ImportNavidrive(imp).ok());
  NaviGenOptions o;
  o.clips_path = dir + "/clips.arrow";
  o.backend = Backend::kReplay;
  o.replay_path = jsonl;
  o.out_path = dir + "/replayed.arrow";
  NaviGenStats stats;
  ASSERT_TRUE(RunNaviGen(o, &stats).ok());
  EXPECT_EQ(stats.rows, 195);
  EXPECT_EQ(stats.replay_missing, 0);
  // Every released reasoning parses into the three sections.
  EXPECT_EQ(stats.rows_with_error, 0) << (stats.first_errors.empty() ? "" : stats.first_errors[0]);
  const auto action = ReadColumn(o.out_path, "action");
  EXPECT_EQ(*action[0],
            "Begin to decelerate further and prepare to stop at the stop line. If safe to do so, signal left to prepare "
            "for a left turn once the light turns green, keeping an eye on the oncoming SUV.");
  EXPECT_EQ(ReadColumn(o.out_path, "text"), ReadColumn(dir + "/reasons.arrow", "text"));  // the importer's copy

  // The val file has none of the train tokens: every row is reported, none invented.
  o.replay_path = kReasons + "/nuscenes_reasons_mini_val_Qwen_8B.jsonl";
  o.out_path = dir + "/none.arrow";
  EXPECT_FALSE(RunNaviGen(o, &stats).ok());  // no row got any text
  EXPECT_EQ(stats.replay_missing, 195);
  EXPECT_EQ(stats.replay_unused, 49);
  const auto errors = ReadColumn(o.out_path, "error");
  EXPECT_EQ(*errors[0], "no reasoning for token ebce5a3b3484446580028d6538e69a81 in " + o.replay_path);
  o.strict = true;
  o.out_path = dir + "/strict.arrow";
  EXPECT_FALSE(RunNaviGen(o).ok());
  EXPECT_FALSE(std::filesystem::exists(o.out_path));
  std::filesystem::remove_all(dir);
}

// The registry is the one list of backends: names round-trip, every Backend has one entry, and
// the usage errors name the choices from it.
TEST(Registry, OneEntryPerBackendNamesRoundTripAndErrorsListThem) {
  std::set<std::string_view> names;
  for (const NavigatorEntry& e : Navigators()) {
    EXPECT_TRUE(names.insert(e.name).second) << e.name;
    EXPECT_EQ(ParseBackend(e.name).value(), e.backend) << e.name;
    EXPECT_EQ(BackendName(e.backend), e.name);
    EXPECT_EQ(&NavigatorFor(e.backend), &e);
    EXPECT_FALSE(e.help.empty()) << e.name;
    EXPECT_NE(e.create, nullptr) << e.name;
    EXPECT_NE(e.check, nullptr) << e.name;
  }
  EXPECT_EQ(names.size(), 4u);
  EXPECT_EQ(BackendNameList(), "grounded, replay, openai or none");
  const auto bad = ParseBackend("gpt");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(bad.status().message(), "--backend 'gpt': expected grounded, replay, openai or none");

  NaviGenOptions o;
  EXPECT_EQ(o.Check().message(), "--clips is required");
  o.clips_path = "c.arrow";
  o.out_path = "r.arrow";
  EXPECT_TRUE(o.Check().ok()) << o.Check().ToString();
  o.backend = Backend::kReplay;
  EXPECT_EQ(o.Check().message(), "--backend replay needs --replay F.jsonl");
  o.replay_path = "r.jsonl";
  EXPECT_TRUE(o.Check().ok());
  o.backend = Backend::kGrounded;
  EXPECT_EQ(o.Check().message(), "--replay is only used with --backend replay");
  o.replay_path.clear();
  o.backend = Backend::kOpenAi;
  EXPECT_NE(o.Check().message().find("needs --model"), std::string::npos) << o.Check().message();
  o.model = "m";
  o.sampling.top_p = 0;
  EXPECT_EQ(o.Check().message(), "--top-p 0: expected (0, 1]");
  o.sampling.top_p = 1;
  o.image.jpeg_quality = 0;
  EXPECT_EQ(o.Check().message(), "--jpeg-quality 0: expected 1..100");
  o.image.jpeg_quality = 85;
  EXPECT_TRUE(o.Check().ok());
  EXPECT_EQ(cli::ExitCodeFor(RunNaviGen(NaviGenOptions{})), cli::kExitUsageError);
}

TEST(Prompt, LoadReadsTheEmbeddedTemplatesOnceOrADirectory) {
  const auto embedded = PromptTemplates::Load("");
  ASSERT_TRUE(embedded.ok()) << embedded.status().ToString();
  EXPECT_EQ(embedded->source, "embedded");
  EXPECT_EQ(embedded->Hash(), PromptTemplates::Embedded().Hash());
  const std::string dir = testing::TempDir("prompts");
  ASSERT_TRUE(WriteFileAtomic(dir + "/system.txt", "sys").ok());
  ASSERT_TRUE(WriteFileAtomic(dir + "/user.txt", "speed {{speed_mps}} {{images}} {{nope}}").ok());
  const auto bad = PromptTemplates::Load(dir);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("unknown placeholder {{nope}}"), std::string::npos) << bad.status().message();
  ASSERT_TRUE(WriteFileAtomic(dir + "/user.txt", "speed {{speed_mps}} {{images}} end").ok());
  const auto good = PromptTemplates::Load(dir);
  ASSERT_TRUE(good.ok()) << good.status().ToString();
  EXPECT_EQ(good->source, dir);
  auto r = RenderPrompt(*good, StraightClip("tok", 5.0));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->user_before_images, "speed 5.00 ");
  EXPECT_EQ(r->user_after_images, " end");
  std::filesystem::remove_all(dir);
}

TEST(Replay, BadLinesNamedByLine) {
  const std::string dir = testing::TempDir("replay_bad");
  {
    std::ofstream f(dir + "/r.jsonl");
    f << R"({"token": ["a"], "reasons": ["Perception: x\nAction: Stop.\nReasoning: y"]})" << "\n"
      << "{not json\n\n"
      << R"({"token": ["b", "c"], "reasons": ["z"]})" << "\n"
      << R"({"token": "d", "reasons": "Action: go"})" << "\n"
      << R"({"token": ["a"], "reasons": ["dup"]})" << "\n"
      << R"({"token": ["e"]})" << "\n";
  }
  auto t = LoadReplay(dir + "/r.jsonl");
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(t->text_by_token.size(), 2u);
  EXPECT_EQ(t->text_by_token.at("d"), "Action: go");
  EXPECT_EQ(t->duplicates, 1);
  ASSERT_EQ(t->unusable.size(), 3u);
  EXPECT_EQ(t->unusable[0], "line 2: malformed JSON");
  EXPECT_EQ(t->unusable[1].rfind("line 4: \"token\" is neither", 0), 0u) << t->unusable[1];
  EXPECT_EQ(t->unusable[2], "line 7: token e: no \"reasons\" field");
  ASSERT_TRUE(WriteFileAtomic(dir + "/empty.jsonl", "{bad\n").ok());
  auto e = LoadReplay(dir + "/empty.jsonl");
  EXPECT_FALSE(e.ok());
  EXPECT_NE(e.status().message().find("empty.jsonl: no usable record"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(Score, ReleasedQwenReasoningAgainstReleasedCommands) {
  const std::string jsonl = kReasons + "/nuscenes_reasons_mini_val_Qwen_8B.jsonl";
  if (!std::filesystem::exists(jsonl)) GTEST_SKIP() << jsonl << " absent (no ../shared/data)";
  const std::string dir = testing::TempDir("score");
  release::ImportOptions import_options;
  import_options.jsonl_path = jsonl;
  import_options.out_dir = dir;
  ASSERT_TRUE(release::ImportNavidrive(import_options).ok());
  ScoreOptions o{dir + "/reasons.arrow", dir + "/commands.arrow", dir + "/score.json"};
  auto r = RunScore(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->n, 49);
  EXPECT_EQ(r->no_action, 0);
  // The first val record: command Hard_Right, action "Slow down and prepare to yield to the
  // pedestrian..." -> stop/slow; so at least one Hard_Right row is counted as stop/slow.
  EXPECT_GE(r->by_command[4][static_cast<int>(Intent::kStopSlow)], 1);
  int64_t sum = 0;
  for (const auto& row : r->confusion) {
    for (int64_t v : row) sum += v;
  }
  EXPECT_EQ(sum, 49);
  // Per axis: every row has an Action, so every row is scored longitudinally, and laterally every
  // row whose released command is not Decelerate_Stop, in the row of its command's side.
  std::map<std::string, int> by_side;
  {
    std::ifstream in(jsonl);
    for (std::string line; std::getline(in, line);) {
      if (line.empty()) continue;
      const std::string c = nlohmann::json::parse(line)["command"];
      by_side[c.find("Left") != std::string::npos    ? "left"
              : c.find("Right") != std::string::npos ? "right"
              : c == "<Keep_Straight>"               ? "straight"
                                                     : "stop"]++;
    }
  }
  EXPECT_EQ(r->longitudinal_n(), 49);
  EXPECT_EQ(r->longitudinal[1][0] + r->longitudinal[1][1], by_side["stop"]);
  EXPECT_EQ(r->lateral_n(), 49 - by_side["stop"]);
  for (int side = 0; side < 3; ++side) {
    int64_t row = 0;
    for (int64_t v : r->lateral[side]) row += v;
    EXPECT_EQ(row, by_side[std::string(kLateralNames[side])]) << kLateralNames[side];
  }
  const nlohmann::json j = nlohmann::json::parse(std::ifstream(dir + "/score.json"));
  EXPECT_EQ(j["lateral"]["n"], r->lateral_n());
  EXPECT_EQ(j["longitudinal"]["agree"], r->longitudinal_agree());
  std::filesystem::remove_all(dir);
}

// Every cue counts, each on its axis: the first-cue class of "slow down and steer right" is
// stop/slow, but it also steers right.
TEST(Score, EveryCueCountsOnItsAxis) {
  const ActionCues both = FindCues("Slow down and steer right around the parked van.");
  EXPECT_TRUE(both.slow);
  EXPECT_TRUE(both.right);
  EXPECT_FALSE(both.left);
  EXPECT_EQ(LateralOf(both), Lateral::kRight);
  EXPECT_EQ(ClassifyAction("Slow down and steer right around the parked van."), Intent::kStopSlow);
  const ActionCues keep = FindCues("Keep straight and maintain the current speed.");
  EXPECT_TRUE(keep.keep);
  EXPECT_FALSE(keep.slow);
  EXPECT_EQ(LateralOf(keep), Lateral::kStraight);
  EXPECT_EQ(LateralOf(FindCues("Turn left at the junction, then merge right.")), Lateral::kBoth);
  // A side that no verb takes is not a lateral cue.
  EXPECT_EQ(LateralOf(FindCues("Proceed, watching the truck on the left.")), Lateral::kStraight);
  EXPECT_EQ(LateralOf(FindCues("Prepare for a left turn once the light turns green.")), Lateral::kLeft);
}

}  // namespace
}  // namespace navidrive::navi
