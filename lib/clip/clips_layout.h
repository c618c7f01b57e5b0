// The layout of a clip: how many keyframes it holds and how its columns pack them. Every domain
// that counts waypoints or cameras takes the numbers from here (schemas/clips.json declares the
// same widths), so they cannot drift apart.
#pragma once

#include <array>

namespace navidrive::clip {

inline constexpr int kNumPast = 4;     // keyframes before the current one, t = -2.0 ... -0.5 s
inline constexpr int kNumFuture = 12;  // keyframes after it: waypoint i at t = 0.5 (i + 1) s
inline constexpr int kWindow = kNumPast + 1 + kNumFuture;

inline constexpr int kValuesPerWaypoint = 3;  // x, y, yaw
inline constexpr int kPastWidth = kNumPast * kValuesPerWaypoint;      // wp_past: 12
inline constexpr int kFutureWidth = kNumFuture * kValuesPerWaypoint;  // wp_future: 36
inline constexpr int kAccelWidth = 2;                                 // accel_mps2: x, y
inline constexpr int kKeyframeTimeWidth = kNumPast + kNumFuture;      // keyframe_time_s: 16
inline constexpr int kPoseWidth = 7;                                  // tx, ty, tz, qw, qx, qy, qz

// image_paths order (the released records' order); cam_intrinsic / cam_extrinsic follow it.
inline constexpr int kNumCameras = 6;
inline constexpr std::array<const char*, kNumCameras> kCameraNames = {
    "CAM_BACK", "CAM_BACK_LEFT", "CAM_FRONT_LEFT", "CAM_FRONT", "CAM_FRONT_RIGHT", "CAM_BACK_RIGHT"};
inline constexpr int kCamFront = 3;
inline constexpr int kIntrinsicValues = 9;  // row-major 3x3
inline constexpr int kExtrinsicValues = kPoseWidth;
inline constexpr int kIntrinsicWidth = kIntrinsicValues * kNumCameras;  // cam_intrinsic: 54
inline constexpr int kExtrinsicWidth = kExtrinsicValues * kNumCameras;  // cam_extrinsic: 42

// The last future waypoint's x and y within a wp_future row (the endpoint the command rule reads).
inline constexpr int kEndpointX = kFutureWidth - kValuesPerWaypoint;
inline constexpr int kEndpointY = kEndpointX + 1;

}  // namespace navidrive::clip
