// Comfort and progress of a planned trajectory, computable from the trajectory alone, as NAVSIM's
// PDM score has them (Dauner et al., 2024): the plan, with the ego at the origin at t = 0 and its
// waypoints every 0.5 s, is differentiated with a Savitzky-Golay filter (window 5, order 2: a
// least-squares quadratic over the 5 nearest points, shifted inward at the ends), and it is
// comfortable when at every point
//   longitudinal acceleration in (-4.05, 2.40) m/s^2, |lateral acceleration| < 4.89 m/s^2,
//   |jerk| < 8.37 m/s^3, |longitudinal jerk| < 4.13 m/s^3,
//   |yaw rate| < 0.95 rad/s, |yaw acceleration| < 1.93 rad/s^2.
// The heading is the direction of the filtered velocity (kept while the speed is under 0.2 m/s,
// 0 before it first moves). Progress is how far the plan's last waypoint gets along the
// ground-truth path, as a fraction of the truth's own progress to the same time (NAVSIM's ego
// progress needs its PDM planner and a map; this needs neither).
#pragma once

#include <array>
#include <vector>

#include "eval/metrics.h"

namespace navidrive::eval {

struct ComfortBounds {
  double lon_accel_min = -4.05, lon_accel_max = 2.40;
  double lat_accel = 4.89, jerk = 8.37, lon_jerk = 4.13, yaw_rate = 0.95, yaw_accel = 1.93;
};

// The extreme value of each term over the trajectory's points.
struct ComfortTerms {
  double lon_accel_min = 0, lon_accel_max = 0;  // m/s^2
  double lat_accel = 0, jerk = 0, lon_jerk = 0, yaw_rate = 0, yaw_accel = 0;  // largest |.|
  bool comfortable = true;
};
inline constexpr int kNumComfortTerms = 7;  // in the order above, lon_accel_min first
inline constexpr std::array<const char*, kNumComfortTerms> kComfortTermKeys = {
    "lon_accel_min_mps2", "lon_accel_max_mps2", "lat_accel_abs_mps2", "jerk_abs_mps3",
    "lon_jerk_abs_mps3",  "yaw_rate_abs_rps",   "yaw_accel_abs_rps2"};
double ComfortTerm(const ComfortTerms& t, int term);
// Each term's extreme over many trajectories: the lowest and highest longitudinal acceleration,
// the largest of the others; NaN for none.
std::array<double, kNumComfortTerms> WorstComfort(const std::vector<ComfortTerms>& terms);

// xy: num_waypoints (x, y) pairs (6 or 12), ego frame, waypoint i at 0.5 (i + 1) s; finite.
ComfortTerms Comfort(const double* xy, int num_waypoints, const ComfortBounds& bounds = {});

// The plan's progress along the truth (both num_waypoints long): the arc length of the truth
// polyline (from the origin) at the point nearest the plan's last waypoint, over the truth's
// length to its waypoint num_waypoints - 1; at most 1. A truth that moves under 1 m leaves nothing
// to fall short of: 1.
double Progress(const double* plan_xy, const double* truth_xy, int num_waypoints);

}  // namespace navidrive::eval
