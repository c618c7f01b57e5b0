#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "release/navidrive_jsonl.h"
#include "command/command.h"
#include "command/labeler.h"
#include "shard/reader.h"

namespace navidrive::command {
namespace {

const std::string kData = "../shared/data";

TEST(Command, RuleByHand) {
  Thresholds t;
  EXPECT_EQ(ClassifyEndpoint(5.0, 0, t), Command::kDecelerateStop);
  EXPECT_EQ(ClassifyEndpoint(5.01, 9, t), Command::kHardLeft);
  EXPECT_EQ(ClassifyEndpoint(20, 5.0, t), Command::kSlightLeft);
  EXPECT_EQ(ClassifyEndpoint(20, 2.0, t), Command::kKeepStraight);
  EXPECT_EQ(ClassifyEndpoint(20, -2.0, t), Command::kKeepStraight);
  EXPECT_EQ(ClassifyEndpoint(20, -2.001, t), Command::kKeepStraight);  // rounds to -2.00
  EXPECT_EQ(ClassifyEndpoint(20, -2.01, t), Command::kSlightRight);
  EXPECT_EQ(ClassifyEndpoint(20, -5.0, t), Command::kSlightRight);
  EXPECT_EQ(ClassifyEndpoint(20, -5.01, t), Command::kHardRight);
  t.round_decimals = -1;
  EXPECT_EQ(ClassifyEndpoint(20, -2.001, t), Command::kSlightRight);
  t.slight_y_m = 3;
  EXPECT_EQ(ClassifyEndpoint(20, -2.5, t), Command::kKeepStraight);
  EXPECT_EQ(*ParseCommand("<Hard_Left>"), Command::kHardLeft);
  EXPECT_FALSE(ParseCommand("Left").ok());
  t.hard_y_m = 1;
  EXPECT_EQ(t.Check().message(), "command thresholds: need 0 <= slight_y_m <= hard_y_m");
}

TEST(Command, PastHeadingByHand) {
  Thresholds t;
  // Straight at 10 m/s: past keyframes 20, 15, 10, 5 m behind -> 60 m ahead, y = 0.
  const double straight[12] = {-20, 0, 0, -15, 0, 0, -10, 0, 0, -5, 0, 0};
  EXPECT_EQ(ClassifyPastHeading(straight, t), Command::kKeepStraight);
  // Standing still.
  const double still[12] = {};
  EXPECT_EQ(ClassifyPastHeading(still, t), Command::kDecelerateStop);
  // Turning left at 0.1 rad/s, 5 m/s: 1 s ago the heading was -0.1 rad; after 6 s the yaw is
  // 0.6 rad, y = r (1 - cos 0.6) = 50 * 0.1747 = 8.7 m -> Hard_Left (x = 50 sin 0.6 = 28 m).
  const double left[12] = {-10, -1, -0.2, -7.5, -0.6, -0.15, -4.99, -0.25, -0.1, -2.5, -0.06, -0.05};
  EXPECT_EQ(ClassifyPastHeading(left, t), Command::kHardLeft);
  double right[12];
  for (int i = 0; i < 12; ++i) right[i] = (i % 3 == 0) ? left[i] : -left[i];
  EXPECT_EQ(ClassifyPastHeading(right, t), Command::kHardRight);
}

// command-labeler on the imported released records gives back each record's command (all 244).
TEST(Labeler, ReproducesAllReleasedMiniCommands) {
  const std::string dir = kData + "/navidrive-reasons";
  if (!std::filesystem::exists(dir)) GTEST_SKIP() << dir << " absent";
  const auto tmp = std::filesystem::temp_directory_path() / ("navidrive_command_test_" + std::to_string(::getpid()));
  int total = 0;
  for (const char* file : {"nuscenes_reasons_mini_Qwen_8B.jsonl", "nuscenes_reasons_mini_val_Qwen_8B.jsonl"}) {
    const std::string out = (tmp / file).string();
    release::ImportOptions io;
    io.jsonl_path = dir + "/" + file;
    io.out_dir = out;
    ASSERT_TRUE(release::ImportNavidrive(io).ok());
    for (Source source : {Source::kEndpoint, Source::kPastHeading}) {
      LabelerOptions o;
      o.clips_path = out + "/clips.arrow";
      o.out_path = out + "/labels.arrow";
      o.source = source;
      LabelerStats stats;
      const Status st = RunLabeler(o, &stats);
      ASSERT_TRUE(st.ok()) << st.ToString();
      auto reader = shard::ShardReader::Open(o.out_path);
      ASSERT_TRUE(reader.ok());
      auto batch = (*reader)->ReadBatch(0);
      auto tokens = shard::AsString(batch->column(0)).value();
      auto commands = shard::AsString(batch->column(1)).value();
      std::ifstream in(dir + "/" + file);
      int64_t i = 0, same = 0;
      for (std::string line; std::getline(in, line); ++i) {
        const auto r = nlohmann::json::parse(line);
        ASSERT_EQ(std::string(tokens[i]), r["token"][0].get<std::string>());
        const bool eq = "<" + std::string(commands[i]) + ">" == r["command"].get<std::string>();
        same += eq;
        if (source == Source::kEndpoint) {
          EXPECT_TRUE(eq) << file << " row " << i;
        }
      }
      EXPECT_EQ(i, batch->num_rows);
      if (source == Source::kEndpoint) {
        total += static_cast<int>(i);
      } else {
        std::printf("%s: past-heading agrees with the endpoint command on %ld of %ld records\n", file,
                    static_cast<long>(same), static_cast<long>(i));
      }
    }
  }
  EXPECT_EQ(total, 244);
}

}  // namespace
}  // namespace navidrive::command
