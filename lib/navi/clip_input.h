// What the Navigator reads of a clip: ego state, past trajectory, the command, the 6 camera image
// paths and the annotated agents. Loaded whole from a clips shard (a clip row is small; images
// stay on disk), with the optional commands shard checked for row alignment.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "clip/clips_layout.h"
#include "command/command.h"
#include "util/status.h"

namespace navidrive::navi {

// image_paths order of the clips shard (the released records' order).
inline constexpr int kNumCameras = clip::kNumCameras;
inline constexpr const std::array<const char*, kNumCameras>& kClipCameraOrder = clip::kCameraNames;
// The order the Navigator sees them in (a clockwise sweep from the front-left), as indices into
// kClipCameraOrder: FRONT_LEFT, FRONT, FRONT_RIGHT, BACK_RIGHT, BACK, BACK_LEFT.
inline constexpr std::array<int, kNumCameras> kPromptCameraOrder = {2, 3, 4, 5, 0, 1};

struct Agent {
  int frame = 0;  // 0: current keyframe, 1..12: future keyframes
  std::string instance_token;
  std::string category;  // nuScenes category, e.g. vehicle.car, human.pedestrian.adult
  double x = 0, y = 0, z = 0;  // current ego frame, m
  double width = 0, length = 0, height = 0;
  double yaw = 0;
  int visibility = 0;
};

struct ClipInput {
  int64_t row = 0;
  std::string token;
  std::string scene_name;
  std::array<double, 12> wp_past{};    // 4 x (x, y, yaw), oldest first
  std::array<double, 36> wp_future{};  // 12 x (x, y, yaw)
  double speed_mps = 0;
  std::array<double, 2> accel_mps2{};
  double yaw_rate_rps = 0;
  command::Command command = command::Command::kKeepStraight;  // from the commands shard or the endpoint rule
  // clips-shard order (kClipCameraOrder); empty strings where a camera is absent; all empty when
  // the shard has no image_paths column.
  std::array<std::string, kNumCameras> image_paths;
  bool has_agents = false;  // the shard has an agents column
  std::vector<Agent> agents;
};

struct ClipLoadOptions {
  std::string clips_path;
  std::string commands_path;  // optional; empty: the command is derived from wp_future (endpoint rule)
  int64_t row_begin = 0;
  int64_t row_end = -1;  // -1: to the end
};

struct LoadedClips {
  int64_t total_rows = 0;  // rows in the clips shard (before the row range)
  std::string command_source;  // "commands shard" | "endpoint rule"
  std::vector<ClipInput> clips;
};

Result<LoadedClips> LoadClips(const ClipLoadOptions& options);

}  // namespace navidrive::navi
