// Rigid-body poses as nuScenes stores them (translation + unit quaternion w, x, y, z; a pose maps
// its local frame into the parent frame, e.g. ego -> world), and the planar quantities the
// clips need: positions and yaw relative to the current ego frame (x forward, y left, yaw
// counter-clockwise), computed in full 3D as the devkit does before projecting.
#pragma once

#include <array>

#include "util/status.h"

namespace navidrive::nusc {

using Vec3 = std::array<double, 3>;
using Quat = std::array<double, 4>;  // w, x, y, z
using Mat3 = std::array<std::array<double, 3>, 3>;

struct Pose {
  Vec3 translation{0, 0, 0};
  Quat rotation{1, 0, 0, 0};
};

// The tables print unit quaternions to ~8 digits: a norm further from 1 than this is a corrupt
// record, not rounding (within it, RotationMatrix's normalization is the whole correction).
inline constexpr double kQuatNormTolerance = 1e-3;
// No nuScenes map spans more than a few km, and sensors sit within metres of the ego: a
// coordinate farther than this from its frame's origin is a corrupt value.
inline constexpr double kMaxCoordinateM = 1e6;

// Why a pose cannot be used (a rotation that is not a unit quaternion within the tolerance, a
// translation beyond kMaxCoordinateM or not finite); Ok when it can.
Status CheckPose(const Vec3& translation, const Quat& rotation);

Mat3 RotationMatrix(const Quat& q);  // normalizes q
// Yaw of a rotation: the heading of its x axis in the xy plane (the devkit's quaternion_yaw).
double Yaw(const Mat3& r);
double YawOf(const Quat& q);
// Angle wrapped to [-pi, pi).
double WrapAngle(double a);

// `child` (a pose in the parent frame) expressed in the frame of `frame`: the position
// frame^-1 * child.translation and the yaw of frame^-1 * child.rotation.
struct RelativePose2 {
  double x, y, z, yaw;
};
RelativePose2 Relative(const Pose& frame, const Pose& child);

// A point of the parent frame in the frame of `frame`.
Vec3 ToFrame(const Pose& frame, const Vec3& point);

// A pose with its rotation matrix worked out once, for the many boxes put into one frame; the
// results equal the Pose overloads' bit for bit (the same operations in the same order).
struct Frame {
  Vec3 translation{0, 0, 0};
  Mat3 rotation{};
};
Frame MakeFrame(const Pose& pose);
Vec3 ToFrame(const Frame& frame, const Vec3& point);
// child_rotation = RotationMatrix(child.rotation).
RelativePose2 Relative(const Frame& frame, const Vec3& child_translation, const Mat3& child_rotation);

}  // namespace navidrive::nusc
