// driver-sft train on a clip whose waypoint is 1e300: the error names the token and the value, not
// the context length the printed number would overflow.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "common/clips_shard.h"

namespace navidrive {
namespace {

// Exit code and stderr of `NAVIDRIVE_BIN/<tool> <args>` (through the shell, stdout dropped).
int RunBuiltTool(const std::string& tool, const std::string& args, std::string* err) {
  const char* bin = std::getenv("NAVIDRIVE_BIN");
  const std::string err_path = ::testing::TempDir() + "driver_values_err_" + std::to_string(::getpid());
  const std::string cmd = std::string(bin ? bin : NAVIDRIVE_BINARY_DIR "/bin") + "/" + tool + " " + args +
                          " > /dev/null 2> " + err_path;
  const int status = std::system(cmd.c_str());
  err->clear();
  if (std::FILE* f = std::fopen(err_path.c_str(), "r")) {
    char buf[4096];
    for (size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) err->append(buf, n);
    std::fclose(f);
  }
  std::remove(err_path.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(DriverValues, AbsurdWaypointIsAValueErrorNamingTheToken) {
  const std::string dir = ::testing::TempDir() + "driver_values_" + std::to_string(::getpid());
  std::filesystem::create_directories(dir);
  std::vector<test_common::ClipsShardRow> rows(4);
  for (size_t i = 0; i < rows.size(); ++i) {
    rows[i].token = "tok" + std::to_string(i);
    rows[i].speed_mps = 5;
    for (int k = 0; k < 12; ++k) rows[i].wp_future[3 * k] = 2.5 * (k + 1);
  }
  rows[2].wp_future[3 * 7 + 1] = 1e300;
  test_common::ClipsShardColumns columns;
  columns.agents = false;
  ASSERT_TRUE(test_common::WriteClipsShard(dir + "/clips.arrow", rows, columns).ok());
  std::string err;
  ASSERT_EQ(RunBuiltTool("command-labeler", "-q --clips " + dir + "/clips.arrow --out " + dir + "/commands.arrow", &err), 0)
      << err;
  const int rc = RunBuiltTool("driver-sft", "train -q --clips " + dir + "/clips.arrow --commands " + dir +
                                       "/commands.arrow --no-reason --preset tiny --epochs 1 --out " + dir + "/model",
                     &err);
  EXPECT_EQ(rc, 1) << err;
  EXPECT_NE(err.find("row 2 (token tok2): wp_future value 1e+300 is not finite or beyond 1e+06 m"), std::string::npos)
      << err;
  EXPECT_EQ(err.find("context"), std::string::npos) << err;
  std::filesystem::remove_all(dir);
}

// A speed of 1e300 m/s (a corrupt CAN message) went into the ego features and the prompt: train
// and predict refuse it naming the token and the bound.
TEST(DriverValues, ImplausibleSpeedIsAValueErrorNamingTheToken) {
  const std::string dir = ::testing::TempDir() + "driver_values_speed_" + std::to_string(::getpid());
  std::filesystem::create_directories(dir);
  std::vector<test_common::ClipsShardRow> rows(4);
  for (size_t i = 0; i < rows.size(); ++i) {
    rows[i].token = "tok" + std::to_string(i);
    rows[i].speed_mps = 5;
    for (int k = 0; k < 12; ++k) rows[i].wp_future[3 * k] = 2.5 * (k + 1);
  }
  rows[1].speed_mps = 1e300;
  test_common::ClipsShardColumns columns;
  columns.agents = false;
  ASSERT_TRUE(test_common::WriteClipsShard(dir + "/clips.arrow", rows, columns).ok());
  std::string err;
  ASSERT_EQ(RunBuiltTool("command-labeler", "-q --clips " + dir + "/clips.arrow --out " + dir + "/commands.arrow", &err), 0)
      << err;
  const int rc = RunBuiltTool("driver-sft", "train -q --clips " + dir + "/clips.arrow --commands " + dir +
                                       "/commands.arrow --no-reason --preset tiny --epochs 1 --out " + dir + "/model",
                     &err);
  EXPECT_EQ(rc, 1) << err;
  EXPECT_NE(err.find("row 1 (token tok1): speed 1e+300 m/s is beyond 100 m/s"), std::string::npos) << err;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace navidrive
