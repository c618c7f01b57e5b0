// The motion of one synthetic scene: the ego (a unicycle driven by a speed and curvature profile
// chosen by the scenario kind) and the agents around it, sampled at the CAN bus rate (50 Hz).
// Everything is a pure function of (scene index, seed), so datasets are reproducible bit for bit.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "util/rng.h"

namespace navidrive::synth {

// util's generator (std:: distributions differ between libraries, and fixtures must not).
using navidrive::Rng;

// Scenes cycle through the first kNumScenarioKinds kinds. kTrafficLight is outside the cycle: a
// scene is one only when nusc-synth --traffic-lights asks for it.
enum class ScenarioKind { kCruise, kLeftTurn, kRightTurn, kStop, kFollow, kLaneChange, kStartFromStop, kTrafficLight };
inline constexpr int kNumScenarioKinds = 7;
const char* ScenarioName(ScenarioKind kind);

struct EgoState {
  double t_s;          // since the scene's first CAN message
  double x, y, yaw;    // world frame
  double speed_mps;
  double accel_mps2;   // longitudinal
  double yaw_rate_rps;
};

struct AgentState {
  double x, y, yaw;  // world frame, box centre
  double speed_mps;
};

struct Agent {
  std::string category;  // nuScenes category name, e.g. vehicle.car
  std::string attribute;  // e.g. vehicle.moving, vehicle.parked, pedestrian.moving
  double width_m, length_m, height_m;
  std::vector<AgentState> track;  // one per ego state (same time base)
  // The times it exists in, [from_s, to_s): a light that turns red is a green head, then a red one.
  double from_s = -1e300, to_s = 1e300;
  bool PresentAt(double t_s) const { return t_s >= from_s && t_s < to_s; }
};

// nusc-synth's own categories (nuScenes annotates no traffic lights): a signal head at the stop
// line, one instance per colour it shows.
inline constexpr const char* kRedLightCategory = "static_object.traffic_light.red";
inline constexpr const char* kGreenLightCategory = "static_object.traffic_light.green";

// The signal of a kTrafficLight scene. The ego cruises towards it. In a red scene the light turns
// from green to red at red_t_s and the ego, kLightReaction_s later, brakes at a constant
// deceleration and stops at the line; in a green scene it stays green and the ego drives on.
// Before brake_t_s the two are the same motion, so the ego's past cannot tell them apart, while
// from red_t_s the light (what the Navigator sees) does.
inline constexpr double kLightReaction_s = 1.0;
struct TrafficLight {
  bool red = false;      // the scene's light turns red
  double s_m = 0;        // arc length of the light along the ego's path
  double brake_t_s = 0;  // when a red light's braking starts (also drawn for green: the same clock)
  double red_t_s = 0;    // when it turns red: brake_t_s - kLightReaction_s
  bool RedAt(double t_s) const { return red && t_s >= red_t_s; }
};

struct Scenario {
  ScenarioKind kind;
  TrafficLight light;  // kTrafficLight only
  double rate_hz = 50.0;
  std::vector<EgoState> ego;
  std::vector<double> ego_arc_m;  // the ego's arc length along its path, per ego state
  std::vector<Agent> agents;
  std::string description;
};

struct ScenarioOptions {
  double duration_s = 21.5;   // covers the keyframes plus margins for CAN messages
  int num_agents = 12;
  double world_x = 1000, world_y = 1000, world_yaw = 0;
  double lead_in_s = 0.75;  // before the first keyframe (kTrafficLight draws its braking time within the keyframes)
};

Scenario SimulateScenario(ScenarioKind kind, const ScenarioOptions& options, Rng& rng);

// Ego state at time t (linear interpolation between 50 Hz samples; yaw unwrapped).
EgoState EgoAt(const Scenario& s, double t_s);
// The ego's arc length along its path at time t (the same 50 Hz samples as EgoAt).
double EgoArcAt(const Scenario& s, double t_s);
AgentState AgentAt(const Scenario& s, const Agent& a, double t_s);

}  // namespace navidrive::synth
