// Training into a model directory that already holds a run: refused without --overwrite, which
// removes the old run's checkpoints; --resume continues only the same run (seed, schedule); a
// refused resume leaves a finished model as it was.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <string>

#include "driver/driver.h"
#include "driver/model/model_dir.h"
#include "driver_fixture.h"
#include "util/file.h"
#include "util/hash.h"

namespace navidrive::driver {
namespace {

using namespace navidrive::driver::testing;
namespace fs = std::filesystem;

// Every file under `dir` (relative path -> content hash): "as it was" means this is unchanged.
std::map<std::string, std::string> Snapshot(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file()) files[fs::relative(e.path(), dir).string()] = HashFile(e.path().string()).value();
  }
  return files;
}

TEST(Retrain, AnotherRunIntoAModelDirectoryIsRefusedUnlessOverwrite) {
  const fs::path data = TempDir("retrain_data");
  WriteShards(data, FourRows());
  const fs::path dir = TempDir("retrain_model");
  TrainOptions first = TinyTrain(data, dir);
  first.epochs = 3;
  first.seed = 1;
  ASSERT_TRUE(Train(first).ok());
  ASSERT_TRUE(fs::exists(dir / "checkpoints" / "epoch-3.pt"));
  const auto before = Snapshot(dir);

  TrainOptions second = TinyTrain(data, dir);
  second.epochs = 1;
  second.seed = 2;
  const auto refused = Train(second);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(refused.status().message().find("--out " + dir.string() + " already holds a training run"),
            std::string::npos)
      << refused.status().message();
  EXPECT_NE(refused.status().message().find("--overwrite"), std::string::npos);
  EXPECT_EQ(Snapshot(dir), before);

  second.overwrite = true;
  const auto replaced = Train(second);
  ASSERT_TRUE(replaced.ok()) << replaced.status().ToString();
  EXPECT_TRUE(fs::exists(dir / "checkpoints" / "epoch-1.pt"));
  EXPECT_FALSE(fs::exists(dir / "checkpoints" / "epoch-2.pt")) << "the old run's checkpoint is left";
  EXPECT_FALSE(fs::exists(dir / "checkpoints" / "epoch-3.pt")) << "the old run's checkpoint is left";
  EXPECT_FALSE(fs::exists(dir / kIncompleteMarker));
  // What the same options give in a fresh directory: the run is the new one alone.
  TrainOptions fresh = second;
  fresh.overwrite = false;
  fresh.out_dir = TempDir("retrain_fresh").string();
  const auto alone = Train(fresh);
  ASSERT_TRUE(alone.ok());
  EXPECT_EQ(replaced->step_losses, alone->step_losses);
}

TEST(Retrain, ResumeOfAnotherSeedIsRefusedAndLeavesTheDirectoryAsItWas) {
  const fs::path data = TempDir("reseed_data");
  WriteShards(data, FourRows());
  const fs::path dir = TempDir("reseed_model");
  TrainOptions first = TinyTrain(data, dir);
  first.epochs = 1;
  first.seed = 1;
  ASSERT_TRUE(Train(first).ok());
  const auto before = Snapshot(dir);
  TrainOptions resume = TinyTrain(data, dir);
  resume.epochs = 2;
  resume.seed = 2;
  resume.resume = true;
  const auto refused = Train(resume);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(refused.status().message().find("belong to a run with --seed 1, not --seed 2"), std::string::npos)
      << refused.status().message();
  EXPECT_EQ(Snapshot(dir), before);
  // The same seed resumes.
  resume.seed = 1;
  const auto resumed = Train(resume);
  ASSERT_TRUE(resumed.ok()) << resumed.status().ToString();
  EXPECT_EQ(resumed->start_epoch, 1);
}

TEST(Retrain, ResumeRefusedForOtherModelOptionsLeavesAModelPredictCanRead) {
  const fs::path data = TempDir("refused_data");
  WriteShards(data, FourRows());
  const fs::path dir = TempDir("refused_model");
  TrainOptions first = TinyTrain(data, dir);
  first.epochs = 1;
  ASSERT_TRUE(Train(first).ok());
  TrainOptions other = TinyTrain(data, dir);
  other.epochs = 2;
  other.resume = true;
  other.model.d_ff *= 2;
  const auto refused = Train(other);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("other model or prompt options"), std::string::npos)
      << refused.status().message();
  EXPECT_FALSE(fs::exists(dir / kIncompleteMarker)) << "a refused resume marked a finished model incomplete";
  EXPECT_EQ(GreedyWaypoints(dir, data, "pred.arrow").size(), 4u * 12u * 2u);
}

TEST(Retrain, ResumeAndOverwriteTogetherAreAUsageError) {
  TrainOptions o = TinyTrain(TempDir("both_data"), TempDir("both_model"));
  o.resume = true;
  o.overwrite = true;
  const Status st = o.Check();
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("--resume"), std::string::npos) << st.message();
}

}  // namespace
}  // namespace navidrive::driver
