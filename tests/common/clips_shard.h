// The one builder of hand-made clips shards for the tests (navi, eval, viz) and the navi
// benchmark: the declared clips columns, plus, when asked, image_paths, the camera calibration and
// agents, typed as nusc-slice writes them. Rows are plain values; each test suite maps its own clip
// description onto them (tests/navi/test_clips.h, tests/eval/test_clips.h).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "shard/types.h"
#include "util/status.h"

namespace navidrive::test_common {

struct ClipsShardAgent {
  int frame = 0;  // 0: the current keyframe, 1..12: the future ones
  std::string instance_token = "inst";
  std::string category = "vehicle.car";
  double x = 0, y = 0, z = 0.8, width = 1.8, length = 4.5, height = 1.6, yaw = 0;
  int visibility = 2;
};

struct ClipsShardRow {
  std::string token;
  std::string scene_name = "scene-0001";
  int64_t timestamp_us = 0;
  std::array<double, 12> wp_past{};    // 4 x (x, y, yaw)
  std::array<double, 36> wp_future{};  // 12 x (x, y, yaw)
  double speed_mps = 0;
  std::array<double, 2> accel_mps2{};
  double yaw_rate_rps = 0;
  std::string ego_state_source = "can_bus";
  // With ClipsShardColumns::image_paths, in the clips order (CAM_BACK, CAM_BACK_LEFT,
  // CAM_FRONT_LEFT, CAM_FRONT, CAM_FRONT_RIGHT, CAM_BACK_RIGHT); an empty string is written as null.
  std::array<std::string, 6> image_paths;
  // With ClipsShardColumns::calibration: 6 x 3x3 intrinsics, 6 x (x, y, z, qw, qx, qy, qz).
  std::array<double, 54> cam_intrinsic{};
  std::array<double, 42> cam_extrinsic{};
  std::vector<ClipsShardAgent> agents;  // with ClipsShardColumns::agents
  // With ClipsShardColumns::keyframe_times: the 4 past then 12 future keyframes' times (s).
  std::array<double, 16> keyframe_time_s{-2.0, -1.5, -1.0, -0.5, 0.5, 1.0, 1.5, 2.0,
                                         2.5,  3.0,  3.5,  4.0,  4.5, 5.0, 5.5, 6.0};
};

// Which optional columns to write, and the producer named in the schema metadata.
struct ClipsShardColumns {
  bool image_paths = false;
  bool calibration = false;  // cam_intrinsic, cam_extrinsic
  bool agents = true;
  bool keyframe_times = false;  // keyframe_time_s
  int keyframe_time_width = 16;  // its list size (16 as nusc-slice writes it; another to test a reader)
  std::string producer = "test";
};

// The declared clips columns, then image_paths, cam_intrinsic, cam_extrinsic, agents, keyframe_time_s
// (those asked).
Result<shard::Schema> ClipsShardSchema(const ClipsShardColumns& columns);
// One row per entry of `rows`, in order; the error names the row and token that failed.
Status WriteClipsShard(const std::string& path, const std::vector<ClipsShardRow>& rows,
                       const ClipsShardColumns& columns);

}  // namespace navidrive::test_common
