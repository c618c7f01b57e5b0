#include "eval/baselines.h"

#include <algorithm>
#include <cmath>

#include "eval/metrics.h"

namespace navidrive::eval {

Result<Baseline> ParseBaseline(std::string_view text) {
  if (text == "cv") return Baseline::kConstantVelocity;
  if (text == "ca_yr" || text == "ca-yr" || text == "ctra") return Baseline::kConstantAccelYawRate;
  return Status::InvalidArgument("--baseline '{}': expected cv, ca_yr or none", text);
}

Result<std::vector<Baseline>> ParseBaselines(const std::vector<std::string>& names) {
  std::vector<Baseline> out;
  for (const std::string& name : names) {
    if (name == "none") continue;
    NAVI_ASSIGN_OR_RETURN(const Baseline b, ParseBaseline(name));
    out.push_back(b);
  }
  return out;
}

std::string_view BaselineName(Baseline b) { return b == Baseline::kConstantVelocity ? "cv" : "ca_yr"; }

std::string_view BaselineDescription(Baseline b) {
  return b == Baseline::kConstantVelocity
             ? "constant velocity: current speed along the current heading (x = v t, y = 0)"
             : "constant longitudinal acceleration + constant yaw rate from the current ego state, speed clamped at 0";
}

void ConstantVelocity(double speed_mps, double* out) {
  for (int i = 0; i < kNumFuture; ++i) {
    out[2 * i] = speed_mps * kStepS * (i + 1);
    out[2 * i + 1] = 0.0;
  }
}

void ConstantAccelYawRate(double v0, double a, double w, double* out) {
  // Over each sub-step the speed is linear and the heading linear in time; Simpson's rule on 50
  // sub-steps per waypoint is accurate to ~1e-9 m over 6 s. The stop time (v reaches 0 when
  // braking) splits a sub-step exactly, and the car stays put after it.
  constexpr int kSub = 50;
  const double h = kStepS / kSub;
  const double t_stop = a < 0 && v0 > 0 ? -v0 / a : (v0 <= 0 && a <= 0 ? 0.0 : INFINITY);
  auto fx = [&](double t) { return std::max(0.0, v0 + a * t) * std::cos(w * t); };
  auto fy = [&](double t) { return std::max(0.0, v0 + a * t) * std::sin(w * t); };
  double x = 0, y = 0, t = 0;
  for (int i = 0; i < kNumFuture; ++i) {
    for (int s = 0; s < kSub; ++s) {
      const double t0 = t, t1 = std::min(t + h, t_stop);
      if (t1 > t0) {
        const double tm = 0.5 * (t0 + t1), dt = t1 - t0;
        x += dt / 6 * (fx(t0) + 4 * fx(tm) + fx(t1));
        y += dt / 6 * (fy(t0) + 4 * fy(tm) + fy(t1));
      }
      t += h;
    }
    out[2 * i] = x;
    out[2 * i + 1] = y;
  }
}

}  // namespace navidrive::eval
