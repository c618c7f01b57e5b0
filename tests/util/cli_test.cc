#include <gtest/gtest.h>

#include "util/cli.h"
#include "util/progress.h"

namespace navidrive::cli {
namespace {

TEST(Cli, ShardSpecPartitionsEveryRowOnceInOrder) {
  for (int64_t total : {0, 1, 7, 100, 16930}) {
    for (int n : {1, 2, 3, 4, 7}) {
      int64_t expected_begin = 0;
      for (int i = 0; i < n; ++i) {
        const auto [begin, end] = ShardSpec{i, n}.Range(total);
        EXPECT_EQ(begin, expected_begin);
        EXPECT_LE(end - begin, total / n + 1);
        expected_begin = end;
      }
      EXPECT_EQ(expected_begin, total);
    }
  }
}

TEST(Cli, ShardSpecParsing) {
  EXPECT_EQ(ShardSpec::Parse("2/4").value().index, 2);
  EXPECT_EQ(ShardSpec::Parse("2/4").value().count, 4);
  EXPECT_FALSE(ShardSpec::Parse("4/4").ok());
  EXPECT_FALSE(ShardSpec::Parse("-1/4").ok());
  EXPECT_FALSE(ShardSpec::Parse("1of4").ok());
  EXPECT_EQ(ShardSpec::Parse("x/4").status().code(), StatusCode::kInvalidArgument);
}

TEST(Cli, ExitCodes) {
  EXPECT_EQ(ExitCodeFor(Status::Ok()), 0);
  EXPECT_EQ(ExitCodeFor(Status::InvalidArgument("bad flag")), 2);
  EXPECT_EQ(ExitCodeFor(Status::InvalidData("bad file")), 1);
  EXPECT_EQ(ExitCodeFor(Status::IOError("disk")), 1);
}

TEST(Progress, HumanReadableUnits) {
  EXPECT_EQ(HumanCount(950), "950");
  EXPECT_EQ(HumanCount(1530), "1.5 k");
  EXPECT_EQ(HumanCount(2.5e6), "2.5 M");
  EXPECT_EQ(HumanDuration(3.21), "3.2s");
  EXPECT_EQ(HumanDuration(65), "1m05s");
  EXPECT_EQ(HumanDuration(7260), "2h01m");
}

// The options line on stderr: a negative flag that was given reads as given, a URL without its
// credentials.
TEST(Cli, EffectiveOptionsLineSaysWhatWasGiven) {
  cli::Tool tool("t", "test");
  bool agents = true;
  std::string endpoint;
  tool.app().add_flag("!--no-agents", agents, "no agents");
  tool.app().add_option("--endpoint", endpoint, "a URL");
  tool.SetMainBody([] { return Status::Ok(); });
  const char* argv[] = {"t", "--no-agents", "--endpoint", "http://u:sk-5ecret@h/v1"};
  ::testing::internal::CaptureStderr();
  EXPECT_EQ(tool.Run(4, const_cast<char**>(argv)), 0);
  const std::string log = ::testing::internal::GetCapturedStderr();
  EXPECT_FALSE(agents);
  EXPECT_NE(log.find(" --no-agents "), std::string::npos) << log;
  EXPECT_EQ(log.find("--no-agents=false"), std::string::npos) << log;
  EXPECT_NE(log.find("--endpoint=http://[redacted]@h/v1"), std::string::npos) << log;
  EXPECT_EQ(log.find("sk-5ecret"), std::string::npos) << log;
}

}  // namespace
}  // namespace navidrive::cli
