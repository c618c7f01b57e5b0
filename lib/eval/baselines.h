// Built-in baselines from the current ego state alone, so that every report has a floor:
//  * cv     constant velocity: the current speed along the current heading (ego x axis);
//  * ca_yr  constant longitudinal acceleration and constant yaw rate (the CTRA model), the speed
//           clamped at zero (a braking car stops, it does not reverse).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "util/status.h"

namespace navidrive::eval {

enum class Baseline { kConstantVelocity, kConstantAccelYawRate };
Result<Baseline> ParseBaseline(std::string_view text);  // "cv" | "ca_yr"
// --baseline's values in order, "none" skipped: {"none"} gives no baseline.
Result<std::vector<Baseline>> ParseBaselines(const std::vector<std::string>& names);
std::string_view BaselineName(Baseline b);               // "cv" | "ca_yr"
std::string_view BaselineDescription(Baseline b);

// out_xy: 24 values (x, y) at t = 0.5 ... 6.0 s in the current ego frame.
void ConstantVelocity(double speed_mps, double* out_xy);
void ConstantAccelYawRate(double speed_mps, double accel_x_mps2, double yaw_rate_rps, double* out_xy);

}  // namespace navidrive::eval
