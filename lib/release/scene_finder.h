// The scene of a released record, which carries no scene name: its sample token in a dataroot,
// else the dataroot's keyframe nearest its CAM_FRONT capture time (the camera fires within
// ~20 ms of the LIDAR_TOP keyframe), so that records can be split by scene.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "nusc/tables.h"
#include "util/status.h"

namespace navidrive::release {

class SceneFinder {
 public:
  static Result<std::unique_ptr<SceneFinder>> Open(const std::string& dataroot, const std::string& version,
                                                   int64_t max_gap_us);
  // The scene's name; an error saying how far the nearest keyframe is when none is within the gap.
  Result<std::string> SceneOf(const std::string& token, int64_t cam_front_us) const;

 private:
  SceneFinder() = default;
  std::unique_ptr<nusc::Database> db_;
  std::vector<std::pair<int64_t, int32_t>> keyframes_;  // (timestamp, scene), by time
  int64_t max_gap_us_ = 0;
};

}  // namespace navidrive::release
