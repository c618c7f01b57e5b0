#include "clip/plausibility.h"

#include <cmath>

#include <fmt/format.h>

#include "clip/clips_layout.h"

namespace navidrive::clip {
namespace {

bool Beyond(double v, double bound) { return std::isfinite(v) && std::abs(v) > bound; }

}  // namespace

Status PlausibilityBounds::Check() const {
  for (const auto& [flag, v] : {std::pair{"--max-speed-mps", max_speed_mps}, {"--max-accel-mps2", max_accel_mps2},
                                {"--max-waypoint-step-m", max_step_m}}) {
    if (!(v > 0) || !std::isfinite(v)) return Status::InvalidArgument("{} must be a finite number > 0, not {}", flag, v);
  }
  return Status::Ok();
}

std::string ImplausibleEgoState(double speed_mps, double accel_x_mps2, double accel_y_mps2,
                                const PlausibilityBounds& bounds) {
  if (Beyond(speed_mps, bounds.max_speed_mps)) {
    return fmt::format("speed {} m/s is beyond {} m/s", speed_mps, bounds.max_speed_mps);
  }
  for (const double a : {accel_x_mps2, accel_y_mps2}) {
    if (Beyond(a, bounds.max_accel_mps2)) {
      return fmt::format("acceleration {} m/s^2 is beyond {} m/s^2", a, bounds.max_accel_mps2);
    }
  }
  return "";
}

std::string ImplausibleStep(const double* past, const double* future, const PlausibilityBounds& bounds) {
  constexpr int w = kValuesPerWaypoint;
  double px = past[0], py = past[1];
  double t = -0.5 * kNumPast;  // the oldest past waypoint's time, s
  auto step = [&](double x, double y) -> std::string {
    const double d = std::hypot(x - px, y - py);
    const double from = t;
    px = x, py = y, t += 0.5;
    if (!Beyond(d, bounds.max_step_m)) return "";
    return fmt::format("a step of {:.1f} m from t = {} s to {} s is longer than {} m", d, from, from + 0.5,
                       bounds.max_step_m);
  };
  for (int i = 1; i < kNumPast; ++i) {
    if (std::string why = step(past[w * i], past[w * i + 1]); !why.empty()) return why;
  }
  if (std::string why = step(0.0, 0.0); !why.empty()) return why;
  for (int i = 0; i < kNumFuture; ++i) {
    if (std::string why = step(future[w * i], future[w * i + 1]); !why.empty()) return why;
  }
  return "";
}

}  // namespace navidrive::clip
