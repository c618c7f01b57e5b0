// The bounds every reader applies to ego state and waypoints (clip/plausibility.h), against
// hand-made values: the 1e300 speed, a 500 m teleport, and values just inside.
#include "clip/plausibility.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "clip/clips_layout.h"

namespace navidrive::clip {
namespace {

TEST(Plausibility, SpeedAndAccelerationPastTheBoundsAreNamed) {
  const PlausibilityBounds b;
  EXPECT_EQ(ImplausibleEgoState(1e300, 0, 0, b), "speed 1e+300 m/s is beyond 100 m/s");
  EXPECT_EQ(ImplausibleEgoState(-101, 0, 0, b), "speed -101 m/s is beyond 100 m/s");
  EXPECT_EQ(ImplausibleEgoState(10, 0, -31, b), "acceleration -31 m/s^2 is beyond 30 m/s^2");
  EXPECT_EQ(ImplausibleEgoState(100, 30, -30, b), "");  // on the bounds: a (very) fast car
  EXPECT_EQ(ImplausibleEgoState(std::nan(""), 0, 0, b), "");  // non-finite: the readers' own check
  PlausibilityBounds slow;
  slow.max_speed_mps = 5;
  EXPECT_EQ(ImplausibleEgoState(6, 0, 0, slow), "speed 6 m/s is beyond 5 m/s");
}

TEST(Plausibility, AStepLongerThanTheBoundIsNamedWithItsTimes) {
  const PlausibilityBounds b;
  std::array<double, kPastWidth> past{};
  std::array<double, kFutureWidth> future{};
  for (int i = 0; i < kNumPast; ++i) past[kValuesPerWaypoint * i] = -5.0 * (kNumPast - i);  // 10 m/s
  for (int i = 0; i < kNumFuture; ++i) future[kValuesPerWaypoint * i] = 5.0 * (i + 1);
  EXPECT_EQ(ImplausibleStep(past.data(), future.data(), b), "");
  for (int i = 6; i < kNumFuture; ++i) future[kValuesPerWaypoint * i] += 500;  // teleported at waypoint 6
  EXPECT_EQ(ImplausibleStep(past.data(), future.data(), b), "a step of 505.0 m from t = 3 s to 3.5 s is longer than 50 m");
  future.fill(0);
  past[0] = -70;  // the oldest past waypoint 55 m before the next one
  EXPECT_EQ(ImplausibleStep(past.data(), future.data(), b), "a step of 55.0 m from t = -2 s to -1.5 s is longer than 50 m");
}

TEST(Plausibility, BoundsMustBeFiniteAndPositive) {
  PlausibilityBounds b;
  EXPECT_TRUE(b.Check().ok());
  b.max_accel_mps2 = 0;
  EXPECT_NE(b.Check().message().find("--max-accel-mps2 must be a finite number > 0"), std::string::npos);
  b = {};
  b.max_step_m = std::nan("");
  EXPECT_EQ(b.Check().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace navidrive::clip
