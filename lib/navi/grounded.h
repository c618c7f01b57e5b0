// The embedded Navigator: deterministic Perception / Action / Reasoning written from a clip's
// annotations and ego state, no model and no GPU. It sees what a perfect perception stack would:
// the boxes at the current keyframe, and their positions half a second later (frame 1) to tell
// moving from stopped agents. It is a baseline and a fixture, not a VLM: it knows nothing the
// annotations do not say (no lanes, no signs; traffic lights only where the annotations hold
// them: nusc-synth --traffic-lights writes static_object.traffic_light.{red,green}).
#pragma once

#include <string>
#include <vector>

#include "navi/clip_input.h"

namespace navidrive::navi {

struct GroundedOptions {
  int max_agents = 5;                // agents described in Perception (nearest first)
  double moving_speed_mps = 0.5;     // agents faster than this between frame 0 and 1 are moving
  double lane_half_width_m = 2.0;    // |y| below this (and x > 0): in the ego's path
  double lead_range_m = 30.0;        // a vehicle in the path within this is the lead vehicle
  double stop_gap_m = 20.0;          // a stopped lead vehicle closer than this: stop behind it
  double pedestrian_path_half_width_m = 3.0;
  double pedestrian_range_m = 20.0;  // a pedestrian in the path within this: stop / yield
  double pedestrian_stop_m = 12.0;   // closer than this: stop (else slow down and yield)
  double ego_stopped_mps = 0.3;
  double accel_threshold_mps2 = 0.5;
  double yaw_rate_threshold_rps = 0.05;
  double light_range_m = 80.0;       // a traffic light ahead within this decides stop or go
  double light_lateral_m = 8.0;      // |y| below this: the ego's own signal, not a side road's
};

// One agent as the grounded Navigator sees it.
struct AgentObservation {
  std::string kind;       // "car", "truck", "bus", "pedestrian", "cyclist", "barrier", ...
  std::string direction;  // ahead, front-left, left, rear-left, behind, rear-right, right, front-right
  double x = 0, y = 0, distance_m = 0;
  bool motion_known = false;
  bool moving = false;
  double speed_mps = 0;
  std::string heading;  // for moving agents: "travelling the same way", "oncoming", "crossing"
  bool in_path = false;
  bool is_vehicle = false, is_pedestrian = false, is_cyclist = false, is_obstacle = false;
  std::string light;  // a traffic light's colour ("red", "green"); empty for every other agent
};

struct GroundedReply {
  std::string perception, action, reasoning;
  std::string text;  // FormatSections(perception, action, reasoning)
  std::vector<AgentObservation> observed;  // all frame-0 agents, nearest first
};

// "car" from "vehicle.car", "pedestrian" from "human.pedestrian.adult", "barrier" from
// "movable_object.barrier", ...
std::string AgentKind(const std::string& category);
// One of the 8 compass sectors relative to the ego heading, from the bearing atan2(y, x).
std::string DirectionName(double x, double y);

GroundedReply RunGrounded(const ClipInput& clip, const GroundedOptions& options = {});

}  // namespace navidrive::navi
