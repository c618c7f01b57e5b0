// nusc-slice: nuScenes scenes -> clips shard (and optionally the paper's JSON Lines records).
//
// Each scene's keyframes are taken in time order; every run of 4 past + current + 12 future
// consecutive keyframes is a clip (stride 1, n - 16 clips for a scene of n keyframes). Per clip:
//  * wp_past / wp_future: (x, y, yaw) of each keyframe's LIDAR_TOP ego pose in the current one's
//    frame (x forward, y left, yaw counter-clockwise), as the paper's loader computes them.
//  * keyframe_time_s: when those poses were taken, relative to the current one. Keyframes are
//    nominally 0.5 s apart but come every 0.45-0.55 s (0.4-0.75 s at the extremes), so "the
//    waypoint at 1 s" is where the car was at the second future keyframe; eval-l2 uses these times
//    to say how much of an error is that timing.
//  * ego state at the current keyframe (ego_state_source says which):
//      can_bus  - the CAN bus `pose` message nearest in time to the current LIDAR_TOP ego pose:
//                 speed |vel[0:2]|, accel[0:2], yaw rate rotation_rate[2] (the paper's values);
//      ego_pose - where the scene has no CAN bus file (or no message within max_can_gap_s):
//                 backward finite differences of the current and two previous keyframe poses
//                 (past only, so nothing of the future leaks into the input): v = (p0 - p-1) /
//                 dt0 in the current ego frame, speed = |v|, accel = (v - v-1) / ((dt0 + dt1) / 2),
//                 yaw rate = wrap(yaw0 - yaw-1) / dt0. They describe the last half second, not the
//                 instant; expect them to lag the CAN values.
//  * the 6 camera image paths of the current keyframe (the released records' order) with each
//    camera's intrinsic matrix and sensor -> ego extrinsic; null / NaN where a camera is absent.
//  * agents: annotated boxes with visibility >= min_visibility within agent_radius_m of the ego
//    (2D, measured in that keyframe's own ego frame) at the current keyframe (frame 0) and each
//    future keyframe (frame 1..12), with centre, size and yaw in the *current* ego frame.
//
// Skipped, with counts in the log: scenes shorter than 17 keyframes; scenes of the split that are
// not in the dataroot; CAN-blacklisted scenes when exclude_can_blacklist (implied by
// ego_state = can_bus). Errors (naming file and token; nothing is written): malformed tables,
// dangling tokens, duplicate or non-monotonic timestamps, a keyframe without LIDAR_TOP, and in
// can_bus mode a missing CAN file or a keyframe without a pose message within max_can_gap_s.
//
// Heading jumps: a car cannot turn by more than max_heading_step_rad between two keyframes (half
// a second; outside scene-0945 the 700 train scenes turn by at most 0.33 rad, and there the ego
// pose flips by ~pi while the car stands). A window spanning such a step is in a wrong frame (its
// waypoints, yaws and pose-derived yaw rate follow the flip): each is counted and its scene named
// in a warning, and left out when drop_heading_jumps.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "clip/clips_layout.h"  // kNumPast, kNumFuture, kWindow
#include "clip/plausibility.h"
#include "util/status.h"

namespace navidrive::clip {

enum class EgoStateMode { kAuto, kCanBus, kEgoPose };

// window (the default): every run of 17 consecutive keyframes, as above. keyframe: the field's
// planning protocol (UniAD, VAD, ST-P3 score the 6,019 val keyframes so): one clip per keyframe
// sample of each scene, with the past keyframes it has (up to 4) and the future ones up to 3 s
// (kKeyframeHorizon), the keyframe_valid mask saying which are held; a missing keyframe repeats
// the nearest held pose and has a NaN keyframe_time_s. Its ego state is the CAN bus's, else
// ego-pose differences, which need two past keyframes: a scene's first two samples without a CAN
// message are left out, counted (windows_no_ego_state). Only eval-l2 reads these clips.
enum class SliceProtocol { kWindow, kKeyframe };
inline constexpr int kKeyframeHorizon = 6;  // future keyframes of --protocol keyframe: 3 s

struct SliceOptions {
  std::string dataroot;
  std::string version = "v1.0-trainval";
  std::string split;                // train | val | mini_train | mini_val; empty: every scene
  std::vector<std::string> scenes;  // explicit scene names (instead of split)
  std::string out_path;             // clips shard
  EgoStateMode ego_state = EgoStateMode::kAuto;
  SliceProtocol protocol = SliceProtocol::kWindow;
  double max_can_gap_s = 0.5;
  bool exclude_can_blacklist = false;
  bool agents = true;
  double agent_radius_m = 30.0;
  int min_visibility = 2;
  double max_heading_step_rad = 1.5;  // 0: no check
  bool drop_heading_jumps = false;
  // Optional: only the windows whose current keyframe's sample token this file lists
  // (clip/sample_tokens.h); listed tokens that are no window's are counted and the first named.
  std::string sample_tokens_path;
  // A window whose ego state or waypoints break these bounds (a corrupt CAN message, a pose that
  // teleports) is left out, counted and its first tokens named.
  PlausibilityBounds plausible;
  Status Check() const;
};

struct SliceStats {
  int64_t scenes_used = 0;
  int64_t scenes_missing = 0;       // named by the split / --scenes but absent from the dataroot
  int64_t scenes_too_short = 0;
  int64_t scenes_blacklisted = 0;
  int64_t windows = 0;
  int64_t windows_can_bus = 0;
  int64_t windows_ego_pose = 0;
  int64_t can_gap_fallbacks = 0;    // auto mode: CAN file present but no message near the keyframe
  int64_t agents = 0;
  int64_t windows_heading_jump = 0;  // spanning a keyframe step over max_heading_step_rad
  int64_t windows_dropped = 0;       // of those, left out (drop_heading_jumps)
  int64_t windows_not_listed = 0;    // left out: not in --sample-tokens
  int64_t tokens_listed = 0;         // in --sample-tokens
  int64_t tokens_not_windows = 0;    // of those, no window's current keyframe
  int64_t windows_implausible = 0;   // left out: an ego state or a step past the plausible bounds
  int64_t windows_no_ego_state = 0;  // --protocol keyframe: left out, no CAN message and < 2 past keyframes
  int64_t windows_short_future = 0;  // --protocol keyframe: written with less than 3 s of future
  std::vector<std::string> implausible_examples;  // "token: why", the first 5
};

Result<EgoStateMode> ParseEgoStateMode(std::string_view text);  // auto | can_bus | ego_pose
Result<SliceProtocol> ParseSliceProtocol(std::string_view text);  // window | keyframe

Status RunSlice(const SliceOptions& options, SliceStats* stats = nullptr);

}  // namespace navidrive::clip
