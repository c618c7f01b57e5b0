// The driver tests' fixture: hand-made clips / commands / reasons shards whose futures are known
// in closed form (FutureOf), the tiny preset's training options, and readers of what predict
// writes. Expected values in the tests come from these, not from the code under test.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "driver/driver.h"

namespace navidrive::driver::testing {

// A fresh, empty directory under the temp dir (per process).
std::filesystem::path TempDir(const std::string& name);

struct Row {
  std::string token;
  double speed;
  std::string command;
  std::string reason;
  double yaw_rate = 0.0;
  std::optional<std::string> scene = std::nullopt;  // unset: scene-0 / scene-1 by the row's index, alternating
};

// Straight-line futures at each row's speed with a lateral offset per command, so targets differ:
// waypoint i is (speed * 0.5 (i + 1), lateral * (i + 1) + 0.01 * index, 0) with lateral 0.25 for
// Slight_Left, -0.25 for Slight_Right and 0 otherwise. The past is straight along x at the speed.
std::vector<double> FutureOf(const Row& r, int index);

// clips.arrow, commands.arrow, reasons.arrow (and with images, front_<i>.ppm) in `dir`.
void WriteShards(const std::filesystem::path& dir, const std::vector<Row>& rows, bool images = false,
                 const std::vector<std::string>& command_tokens = {});

// The waypoints column of a predictions shard, flat.
std::vector<double> WaypointValues(const std::string& path);

std::vector<Row> FourRows();
ShardPaths PathsIn(const std::filesystem::path& dir);
// 2 epochs of 2 x 2 sequences on one thread with the tiny preset.
TrainOptions TinyTrain(const std::filesystem::path& data, const std::filesystem::path& out);

// Greedy waypoints (k = 1) of a model on the shards in `data`, written beside them as `name`.
std::vector<double> GreedyWaypoints(const std::filesystem::path& model, const std::filesystem::path& data,
                                    const std::string& name);

}  // namespace navidrive::driver::testing
