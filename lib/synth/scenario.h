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

enum class ScenarioKind { kCruise, kLeftTurn, kRightTurn, kStop, kFollow, kLaneChange, kStartFromStop };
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
};

struct Scenario {
  ScenarioKind kind;
  double rate_hz = 50.0;
  std::vector<EgoState> ego;
  std::vector<Agent> agents;
  std::string description;
};

struct ScenarioOptions {
  double duration_s = 21.5;   // covers the keyframes plus margins for CAN messages
  int num_agents = 12;
  double world_x = 1000, world_y = 1000, world_yaw = 0;
};

Scenario SimulateScenario(ScenarioKind kind, const ScenarioOptions& options, Rng& rng);

// Ego state at time t (linear interpolation between 50 Hz samples; yaw unwrapped).
EgoState EgoAt(const Scenario& s, double t_s);
AgentState AgentAt(const Scenario& s, const Agent& a, double t_s);

}  // namespace navidrive::synth
