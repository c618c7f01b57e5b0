#include "command/command.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace navidrive::command {

Result<Command> ParseCommand(std::string_view text) {
  if (text.size() >= 2 && text.front() == '<' && text.back() == '>') text = text.substr(1, text.size() - 2);
  for (int i = 0; i < kNumCommands; ++i)
    if (kCommandNames[i] == text) return static_cast<Command>(i);
  return Status::InvalidData("unknown command '{}'", text);
}

Status Thresholds::Check() const {
  if (!(slight_y_m >= 0 && hard_y_m >= slight_y_m)) {
    return Status::InvalidArgument("command thresholds: need 0 <= slight_y_m <= hard_y_m");
  }
  if (!std::isfinite(stop_x_m)) {
    return Status::InvalidArgument("command thresholds: stop_x_m must be finite");
  }
  if (round_decimals < -1 || round_decimals > 9) {
    return Status::InvalidArgument("command thresholds: round_decimals must be -1 (no rounding) or 0..9");
  }
  return Status::Ok();
}

double RoundLikeRecords(double value, int decimals) {
  if (decimals < 0) return value;
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, static_cast<double>(static_cast<float>(value)));
  return std::strtod(buf, nullptr);
}

Command ClassifyEndpoint(double x, double y, const Thresholds& t) {
  x = RoundLikeRecords(x, t.round_decimals);
  y = RoundLikeRecords(y, t.round_decimals);
  if (x <= t.stop_x_m) return Command::kDecelerateStop;
  if (y > t.hard_y_m) return Command::kHardLeft;
  if (y > t.slight_y_m) return Command::kSlightLeft;
  if (y >= -t.slight_y_m) return Command::kKeepStraight;
  if (y >= -t.hard_y_m) return Command::kSlightRight;
  return Command::kHardRight;
}

Command ClassifyPastHeading(const double* wp_past, const Thresholds& t, double horizon_s) {
  // The keyframe 1 s ago (index 2: t = -1.0 s) gives the chord speed and the mean yaw rate of the
  // last second; the current pose is the origin with yaw 0.
  const double* p = wp_past + 2 * 3;
  const double dt_s = 1.0;
  const double speed_mps = std::hypot(p[0], p[1]) / dt_s;
  const double yaw_rate_rps = -p[2] / dt_s;
  double x, y;
  if (std::abs(yaw_rate_rps) < 1e-6) {
    x = speed_mps * horizon_s;
    y = 0;
  } else {
    const double r = speed_mps / yaw_rate_rps;
    x = r * std::sin(yaw_rate_rps * horizon_s);
    y = r * (1 - std::cos(yaw_rate_rps * horizon_s));
  }
  Thresholds exact = t;
  exact.round_decimals = -1;
  return ClassifyEndpoint(x, y, exact);
}

}  // namespace navidrive::command
