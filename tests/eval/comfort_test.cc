// eval/comfort.h by hand (a constant acceleration is a quadratic, which the filter fits exactly)
// and against tests/eval/comfort_reference.py, an independent implementation in plain Python.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "eval/comfort.h"

namespace navidrive::eval {
namespace {

std::vector<double> Accelerating(double v0, double a, int waypoints = 12) {
  std::vector<double> xy;
  for (int i = 1; i <= waypoints; ++i) {
    const double t = 0.5 * i;
    xy.insert(xy.end(), {v0 * t + 0.5 * a * t * t, 0.0});
  }
  return xy;
}

std::vector<double> Circle(double v, double r) {
  std::vector<double> xy;
  for (int i = 1; i <= 12; ++i) xy.insert(xy.end(), {r * std::sin(v / r * 0.5 * i), r * (1 - std::cos(v / r * 0.5 * i))});
  return xy;
}

TEST(Comfort, AConstantAccelerationIsFittedExactly) {
  for (const double a : {-4.0, 1.0, 2.0, 3.0}) {
    const ComfortTerms t = Comfort(Accelerating(25, a).data(), 12);
    EXPECT_NEAR(t.lon_accel_min, a, 1e-9) << a;
    EXPECT_NEAR(t.lon_accel_max, a, 1e-9) << a;
    EXPECT_NEAR(t.lat_accel, 0, 1e-9);
    EXPECT_NEAR(t.jerk, 0, 1e-9);
    EXPECT_NEAR(t.lon_jerk, 0, 1e-9);
    EXPECT_NEAR(t.yaw_rate, 0, 1e-9);
    EXPECT_EQ(t.comfortable, a > -4.05 && a < 2.40) << a;
  }
  // A 3 s plan: the same on its 7 points.
  EXPECT_NEAR(Comfort(Accelerating(10, 1.5, 6).data(), 6).lon_accel_max, 1.5, 1e-9);
}

TEST(Comfort, MatchesTheIndependentImplementation) {
  struct Case {
    std::vector<double> xy;
    std::array<double, kNumComfortTerms> expected;  // printed by comfort_reference.py
    bool comfortable;
  };
  std::vector<double> offset;
  for (int i = 1; i <= 12; ++i) offset.insert(offset.end(), {static_cast<double>(i), 2.0});
  const std::vector<Case> cases = {
      {Circle(10, 50), {-0.391531, 0.391531, 1.992629, 0.396272, 0.530288, 0.200000, 0.002464}, true},
      // 7.2 m/s^2 lateral at 12 m/s on a 20 m radius (6.96 filtered): not comfortable.
      {Circle(12, 20), {-3.630527, 3.630527, 6.963777, 3.968810, 4.845739, 0.600000, 0.056924}, false},
      {offset, {-1.918064, 0.0, 2.122232, 1.371429, 1.397578, 0.815059, 0.663604}, true},
  };
  for (size_t c = 0; c < cases.size(); ++c) {
    const ComfortTerms t = Comfort(cases[c].xy.data(), 12);
    for (int k = 0; k < kNumComfortTerms; ++k) EXPECT_NEAR(ComfortTerm(t, k), cases[c].expected[k], 1e-6) << c << " " << k;
    EXPECT_EQ(t.comfortable, cases[c].comfortable) << c;
  }
}

TEST(Comfort, WorstTakesEachTermsExtreme) {
  ComfortTerms a, b;
  a.lon_accel_min = -1, a.lon_accel_max = 2, a.yaw_rate = 0.1;
  b.lon_accel_min = -3, b.lon_accel_max = 1, b.yaw_rate = 0.5;
  const auto w = WorstComfort({a, b});
  EXPECT_EQ(w[0], -3);
  EXPECT_EQ(w[1], 2);
  EXPECT_EQ(w[5], 0.5);
  EXPECT_TRUE(std::isnan(WorstComfort({})[0]));
}

// The truth straight at 2 m/s (x = 1 .. 12 m): half speed gets half way; an offset plan that
// ends beside the truth's end, and one that overshoots it, get all the way; a standing truth, 1.
TEST(Comfort, ProgressAlongTheTruth) {
  std::vector<double> truth, half, beside, far, standing(24, 0.0);
  for (int i = 1; i <= 12; ++i) {
    truth.insert(truth.end(), {1.0 * i, 0.0});
    half.insert(half.end(), {0.5 * i, 0.0});
    beside.insert(beside.end(), {1.0 * i, 1.5});
    far.insert(far.end(), {2.0 * i, 0.0});
  }
  EXPECT_NEAR(Progress(half.data(), truth.data(), 12), 0.5, 1e-12);
  EXPECT_NEAR(Progress(beside.data(), truth.data(), 12), 1.0, 1e-12);
  EXPECT_NEAR(Progress(far.data(), truth.data(), 12), 1.0, 1e-12);
  EXPECT_NEAR(Progress(half.data(), truth.data(), 6), 0.5, 1e-12);  // 3 s: 3 m of the truth's 6
  EXPECT_EQ(Progress(half.data(), standing.data(), 12), 1.0);
}

}  // namespace
}  // namespace navidrive::eval
