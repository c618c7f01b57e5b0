#include "nusc/geometry.h"

#include <cmath>
#include <numbers>

namespace navidrive::nusc {

Status CheckPose(const Vec3& t, const Quat& q) {
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  // Written so that a NaN fails it too.
  if (!(std::abs(norm - 1) <= kQuatNormTolerance)) {
    return Status::InvalidData("rotation [{}, {}, {}, {}] is not a unit quaternion (norm {}, allowed 1 +- {})", q[0],
                               q[1], q[2], q[3], norm, kQuatNormTolerance);
  }
  const double distance = std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
  if (!(distance <= kMaxCoordinateM)) {
    return Status::InvalidData("translation [{}, {}, {}] lies {} m from the origin, beyond the {} m any real pose is "
                               "within",
                               t[0], t[1], t[2], distance, kMaxCoordinateM);
  }
  return Status::Ok();
}

Mat3 RotationMatrix(const Quat& q_in) {
  const double n = std::sqrt(q_in[0] * q_in[0] + q_in[1] * q_in[1] + q_in[2] * q_in[2] + q_in[3] * q_in[3]);
  const double w = q_in[0] / n, x = q_in[1] / n, y = q_in[2] / n, z = q_in[3] / n;
  Mat3 r;
  r[0] = {1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)};
  r[1] = {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)};
  r[2] = {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)};
  return r;
}

double Yaw(const Mat3& r) { return std::atan2(r[1][0], r[0][0]); }
double YawOf(const Quat& q) { return Yaw(RotationMatrix(q)); }

double WrapAngle(double a) {
  constexpr double kPi = std::numbers::pi;
  a = std::fmod(a + kPi, 2 * kPi);
  if (a < 0) a += 2 * kPi;
  return a - kPi;
}

Frame MakeFrame(const Pose& pose) { return Frame{pose.translation, RotationMatrix(pose.rotation)}; }

Vec3 ToFrame(const Frame& frame, const Vec3& p) {
  const Mat3& r = frame.rotation;
  const Vec3 d{p[0] - frame.translation[0], p[1] - frame.translation[1], p[2] - frame.translation[2]};
  // r^T d
  return {r[0][0] * d[0] + r[1][0] * d[1] + r[2][0] * d[2], r[0][1] * d[0] + r[1][1] * d[1] + r[2][1] * d[2],
          r[0][2] * d[0] + r[1][2] * d[1] + r[2][2] * d[2]};
}

Vec3 ToFrame(const Pose& frame, const Vec3& p) { return ToFrame(MakeFrame(frame), p); }

RelativePose2 Relative(const Frame& frame, const Vec3& child_translation, const Mat3& rc) {
  const Vec3 p = ToFrame(frame, child_translation);
  const Mat3& rf = frame.rotation;
  // (rf^T rc) column 0 gives the child's x axis in the frame.
  const double m00 = rf[0][0] * rc[0][0] + rf[1][0] * rc[1][0] + rf[2][0] * rc[2][0];
  const double m10 = rf[0][1] * rc[0][0] + rf[1][1] * rc[1][0] + rf[2][1] * rc[2][0];
  return {p[0], p[1], p[2], std::atan2(m10, m00)};
}

RelativePose2 Relative(const Pose& frame, const Pose& child) {
  return Relative(MakeFrame(frame), child.translation, RotationMatrix(child.rotation));
}

}  // namespace navidrive::nusc
