// What a physically possible ego state and trajectory look like, one definition for every reader
// of the values (import-navidrive's records, eval-l2's clips): a finite value past these bounds
// is a corrupt record, not a fast car, and is excluded with its reason instead of read.
#pragma once

#include <string>

#include "util/status.h"

namespace navidrive::clip {

struct PlausibilityBounds {
  double max_speed_mps = 100.0;  // 360 km/h
  double max_accel_mps2 = 30.0;  // 3 g
  double max_step_m = 50.0;      // between waypoints 0.5 s apart: 100 m/s
  Status Check() const;          // each bound finite and > 0 (a usage error names the flag)
};

// Why an ego state is implausible, naming the value and its bound, or "" when it is not. A NaN or
// an infinity is left to the readers' own checks of non-finite values (it passes here).
std::string ImplausibleEgoState(double speed_mps, double accel_x_mps2, double accel_y_mps2,
                                const PlausibilityBounds& bounds);

// Why a clip's waypoints (x, y, yaw triples: `past` the 4 past ones oldest first, the ego origin,
// then `future` the 12 future ones) take a step longer than the bound, or "".
std::string ImplausibleStep(const double* past, const double* future, const PlausibilityBounds& bounds);

}  // namespace navidrive::clip
