#include "synth/scenario.h"

#include <algorithm>
#include <cmath>

#include <fmt/core.h>

namespace navidrive::synth {

const char* ScenarioName(ScenarioKind kind) {
  switch (kind) {
    case ScenarioKind::kCruise: return "cruise";
    case ScenarioKind::kLeftTurn: return "left turn";
    case ScenarioKind::kRightTurn: return "right turn";
    case ScenarioKind::kStop: return "stop";
    case ScenarioKind::kFollow: return "car following";
    case ScenarioKind::kLaneChange: return "lane change";
    case ScenarioKind::kStartFromStop: return "start from stop";
    case ScenarioKind::kTrafficLight: return "traffic light";
  }
  return "?";
}

namespace {

constexpr double kPi = 3.14159265358979323846;

// Smooth step 0 -> 1 over [a, b].
double Ramp(double t, double a, double b) {
  if (t <= a) return 0;
  if (t >= b) return 1;
  const double u = (t - a) / (b - a);
  return u * u * (3 - 2 * u);
}

struct Profile {
  // Commanded acceleration (given the current speed) and curvature at time t.
  double v0 = 8;
  double t1 = 8;          // event time
  double p1 = 0, p2 = 0;  // kind-specific parameters
  double phase = 0;
  double wander = 0;
};

double CommandAccel(ScenarioKind kind, const Profile& p, double t, double v) {
  switch (kind) {
    case ScenarioKind::kCruise:
    case ScenarioKind::kFollow:
    case ScenarioKind::kLaneChange: {
      const double target = p.v0 + 1.2 * std::sin(2 * kPi * t / 14.0 + p.phase);
      return 0.6 * (target - v);
    }
    case ScenarioKind::kLeftTurn:
    case ScenarioKind::kRightTurn: {
      // Slow to the turn speed p2 before the turn, speed up after it.
      const double turn_len = 0.5 * kPi * p.p1 / p.p2;  // quarter circle of radius p1 at speed p2
      const double target = t < p.t1 - 4 ? p.v0 : t < p.t1 + turn_len ? p.p2 : p.v0;
      return std::clamp(0.8 * (target - v), -2.5, 1.8);
    }
    case ScenarioKind::kStop:
      if (t < p.t1) return 0.5 * (p.v0 - v);
      return v > 0 ? -p.p1 : 0.0;
    case ScenarioKind::kStartFromStop:
      if (t < p.t1) return v > 0 ? -3.0 : 0.0;
      return v < p.v0 ? p.p1 : 0.5 * (p.v0 - v);
    case ScenarioKind::kTrafficLight: {
      // Cruise; at a red light (p2 = 1) brake at p1 from t1 to a stop.
      if (p.p2 > 0 && t >= p.t1) return v > 0 ? -p.p1 : 0.0;
      const double target = p.v0 + 1.2 * std::sin(2 * kPi * t / 14.0 + p.phase);
      return 0.6 * (target - v);
    }
  }
  return 0;
}

double CommandCurvature(ScenarioKind kind, const Profile& p, double t, double v) {
  const double wander = p.wander * std::sin(2 * kPi * t / 11.0 + p.phase);
  switch (kind) {
    case ScenarioKind::kLeftTurn:
    case ScenarioKind::kRightTurn: {
      const double turn_len = 0.5 * kPi * p.p1 / p.p2;
      const double sign = kind == ScenarioKind::kLeftTurn ? 1.0 : -1.0;
      const double k = sign / p.p1 * (Ramp(t, p.t1 - 0.7, p.t1 + 0.7) - Ramp(t, p.t1 + turn_len - 0.7, p.t1 + turn_len + 0.7));
      return k + 0.2 * wander;
    }
    case ScenarioKind::kLaneChange: {
      // One period of a sine in curvature moves the car sideways by p1 metres over 4 s.
      if (t < p.t1 || t > p.t1 + 4.0) return wander;
      const double w = 2 * kPi / 4.0;
      const double vv = std::max(v, 1.0);
      return p.p1 * w / (4.0 * vv * vv) * std::sin(w * (t - p.t1)) + wander;
    }
    default: return wander;
  }
}

// Arc-length parametrization of the ego path, for placing agents relative to the road.
struct PathPoint {
  double s, x, y, yaw;
};

PathPoint PathAt(const std::vector<PathPoint>& path, double s) {
  if (s <= path.front().s) {
    const PathPoint& p = path.front();
    const double d = s - p.s;
    return {s, p.x + d * std::cos(p.yaw), p.y + d * std::sin(p.yaw), p.yaw};
  }
  if (s >= path.back().s) {
    const PathPoint& p = path.back();
    const double d = s - p.s;
    return {s, p.x + d * std::cos(p.yaw), p.y + d * std::sin(p.yaw), p.yaw};
  }
  const auto it = std::lower_bound(path.begin(), path.end(), s, [](const PathPoint& p, double v) { return p.s < v; });
  const PathPoint& b = *it;
  const PathPoint& a = *(it - 1);
  const double u = b.s > a.s ? (s - a.s) / (b.s - a.s) : 0.0;
  return {s, a.x + u * (b.x - a.x), a.y + u * (b.y - a.y), a.yaw + u * (b.yaw - a.yaw)};
}

AgentState OnPath(const std::vector<PathPoint>& path, double s, double lateral_m, double yaw_offset, double speed) {
  const PathPoint p = PathAt(path, s);
  return {p.x - lateral_m * std::sin(p.yaw), p.y + lateral_m * std::cos(p.yaw), p.yaw + yaw_offset, speed};
}

// The kind's speed and curvature profile. The draws are part of the scene's stream, so their
// order (phase, wander, event time, then the kind's own) fixes every dataset's bytes.
Profile DrawProfile(ScenarioKind kind, Rng& rng) {
  Profile p;
  p.phase = rng.Uniform(0, 2 * kPi);
  p.wander = rng.Uniform(0.0, 0.003);
  p.t1 = rng.Uniform(5.0, 11.0);
  switch (kind) {
    case ScenarioKind::kCruise: p.v0 = rng.Uniform(6, 13); break;
    case ScenarioKind::kFollow: p.v0 = rng.Uniform(4, 10); break;
    case ScenarioKind::kLaneChange:
      p.v0 = rng.Uniform(8, 13);
      p.p1 = rng.Chance(0.5) ? 3.5 : -3.5;
      break;
    case ScenarioKind::kLeftTurn:
    case ScenarioKind::kRightTurn:
      p.v0 = rng.Uniform(7, 11);
      p.p1 = kind == ScenarioKind::kLeftTurn ? rng.Uniform(11, 16) : rng.Uniform(7, 11);  // radius
      p.p2 = rng.Uniform(4.0, 6.0);                                                      // turn speed
      break;
    case ScenarioKind::kStop:
      p.v0 = rng.Uniform(5, 11);
      p.p1 = rng.Uniform(1.5, 3.0);  // deceleration
      break;
    case ScenarioKind::kStartFromStop:
      p.v0 = rng.Uniform(7, 11);
      p.p1 = rng.Uniform(1.2, 2.2);  // acceleration
      p.t1 = rng.Uniform(3, 9);
      break;
    case ScenarioKind::kTrafficLight:
      p.v0 = rng.Uniform(7, 13);
      p.p1 = rng.Uniform(1.2, 2.5);       // deceleration at red
      p.p2 = rng.Chance(0.5) ? 1.0 : 0.0;  // red
      break;
  }
  return p;
}

// The ego as a unicycle following the profile's commands, one state per 1 / rate_hz.
std::vector<EgoState> DriveEgo(ScenarioKind kind, const Profile& p, const ScenarioOptions& o, double rate_hz) {
  std::vector<EgoState> ego;
  const double dt = 1.0 / rate_hz;
  const int n = static_cast<int>(o.duration_s * rate_hz) + 1;
  EgoState s{0, o.world_x, o.world_y, o.world_yaw, 0, 0, 0};
  s.speed_mps = kind == ScenarioKind::kStartFromStop ? 0.0 : p.v0;
  double accel = 0;
  for (int i = 0; i < n; ++i) {
    s.t_s = i * dt;
    const double cmd = CommandAccel(kind, p, s.t_s, s.speed_mps);
    accel += (cmd - accel) * std::min(1.0, dt / 0.4);  // actuator lag keeps jerk realistic
    if (s.speed_mps <= 0 && accel < 0) accel = 0;
    const double kappa = CommandCurvature(kind, p, s.t_s, s.speed_mps);
    s.accel_mps2 = accel;
    s.yaw_rate_rps = s.speed_mps * kappa;
    ego.push_back(s);
    const double v_next = std::max(0.0, s.speed_mps + accel * dt);
    const double v_mid = 0.5 * (s.speed_mps + v_next);
    const double yaw_mid = s.yaw + 0.5 * v_mid * kappa * dt;
    s.x += v_mid * std::cos(yaw_mid) * dt;
    s.y += v_mid * std::sin(yaw_mid) * dt;
    s.yaw += v_mid * kappa * dt;
    s.speed_mps = v_next;
  }
  return ego;
}

// The road the agents are placed on: the ego path thinned to 5 cm steps, and the ego's own arc
// length at every state.
struct Road {
  std::vector<PathPoint> path;
  std::vector<double> ego_s;
  double s_end = 0;
};

Road RoadOf(const std::vector<EgoState>& ego) {
  Road road;
  double arc = 0;
  for (size_t i = 0; i < ego.size(); ++i) {
    if (i > 0) arc += std::hypot(ego[i].x - ego[i - 1].x, ego[i].y - ego[i - 1].y);
    if (road.path.empty() || arc - road.path.back().s > 0.05 || i + 1 == ego.size()) {
      road.path.push_back({arc, ego[i].x, ego[i].y, ego[i].yaw});
    }
  }
  road.ego_s.resize(ego.size());
  arc = 0;
  for (size_t i = 0; i < ego.size(); ++i) {
    if (i > 0) arc += std::hypot(ego[i].x - ego[i - 1].x, ego[i].y - ego[i - 1].y);
    road.ego_s[i] = arc;
  }
  road.s_end = arc;
  return road;
}

Agent& AddAgent(Scenario& sc, std::string category, std::string attribute, double w, double l, double h) {
  sc.agents.push_back(Agent{std::move(category), std::move(attribute), w, l, h, {}});
  sc.agents.back().track.reserve(sc.ego.size());
  return sc.agents.back();
}

// The agent the kind is about: a lead car to follow, a pedestrian to stop for.
void AddScenarioAgent(Scenario& sc, const Profile& p, const Road& road, const ScenarioOptions& o, Rng& rng) {
  if (sc.kind == ScenarioKind::kFollow) {
    // The lead keeps a time headway ahead of the ego in its lane.
    Agent& lead = AddAgent(sc, "vehicle.car", "vehicle.moving", rng.Uniform(1.8, 2.0), rng.Uniform(4.3, 4.9), 1.7);
    const double headway_s = rng.Uniform(1.2, 2.0);
    for (size_t i = 0; i < sc.ego.size(); ++i) {
      const double gap = 7.0 + headway_s * sc.ego[i].speed_mps;
      lead.track.push_back(OnPath(road.path, road.ego_s[i] + gap, 0.0, 0.0, sc.ego[i].speed_mps));
    }
  }
  if (sc.kind == ScenarioKind::kStop) {
    // A pedestrian crosses where the ego stops.
    double t_stop = o.duration_s;
    for (const EgoState& e : sc.ego) {
      if (e.t_s > p.t1 && e.speed_mps <= 0.01) {
        t_stop = e.t_s;
        break;
      }
    }
    const double s_stop = road.ego_s[std::min(sc.ego.size() - 1, static_cast<size_t>(t_stop * sc.rate_hz))];
    Agent& ped = AddAgent(sc, "human.pedestrian.adult", "pedestrian.moving", 0.65, 0.7, 1.75);
    const double v_walk = rng.Uniform(1.1, 1.5);
    for (const EgoState& e : sc.ego) {
      const double lateral = std::clamp(-7.0 + v_walk * (e.t_s - (t_stop - 3.0)), -7.0, 9.0);
      ped.track.push_back(OnPath(road.path, s_stop + 5.0, lateral, kPi / 2, v_walk));
    }
  }
}

// One agent of the street scene around the ego: parked or oncoming cars, pedestrians on the
// pavement, a cyclist or a barrier.
void AddBackgroundAgent(Scenario& sc, const Road& road, Rng& rng) {
  const std::vector<PathPoint>& path = road.path;
  const double s_end = road.s_end;
  const int type = rng.Int(0, 9);
  const double side = rng.Chance(0.5) ? 1.0 : -1.0;
  if (type <= 3) {  // parked vehicle at the kerb
    const bool truck = rng.Chance(0.2);
    Agent& a = AddAgent(sc, truck ? "vehicle.truck" : "vehicle.car", "vehicle.parked",
                        truck ? 2.5 : rng.Uniform(1.8, 2.0), truck ? rng.Uniform(6.5, 8.5) : rng.Uniform(4.2, 4.9),
                        truck ? 3.0 : 1.7);
    const double s0 = rng.Uniform(-10, s_end + 40);
    const double lateral = side * rng.Uniform(4.3, 5.5);
    for (size_t i = 0; i < sc.ego.size(); ++i) a.track.push_back(OnPath(path, s0, lateral, 0.0, 0.0));
  } else if (type <= 5) {  // oncoming traffic in the left lane
    Agent& a = AddAgent(sc, "vehicle.car", "vehicle.moving", rng.Uniform(1.8, 2.0), rng.Uniform(4.2, 4.9), 1.7);
    const double v = rng.Uniform(6, 12);
    const double s0 = rng.Uniform(20, s_end + 150);
    for (const EgoState& e : sc.ego) a.track.push_back(OnPath(path, s0 - v * e.t_s, 3.5, kPi, v));
  } else if (type <= 7) {  // pedestrian on the pavement
    Agent& a = AddAgent(sc, "human.pedestrian.adult", "pedestrian.moving", rng.Uniform(0.55, 0.75),
                        rng.Uniform(0.6, 0.8), rng.Uniform(1.6, 1.9));
    const double v = rng.Uniform(0.9, 1.6) * (rng.Chance(0.5) ? 1 : -1);
    const double s0 = rng.Uniform(-10, s_end + 30);
    const double lateral = side * rng.Uniform(6.5, 8.5);
    for (const EgoState& e : sc.ego) {
      a.track.push_back(OnPath(path, s0 + v * e.t_s, lateral, v > 0 ? 0.0 : kPi, std::fabs(v)));
    }
  } else if (type == 8) {  // cyclist on the right edge
    Agent& a = AddAgent(sc, "vehicle.bicycle", "cycle.with_rider", 0.6, 1.8, 1.5);
    const double v = rng.Uniform(3, 5);
    const double s0 = rng.Uniform(0, s_end);
    for (const EgoState& e : sc.ego) a.track.push_back(OnPath(path, s0 + v * e.t_s, -2.8, 0.0, v));
  } else {  // barrier at the road edge
    Agent& a = AddAgent(sc, "movable_object.barrier", "", 2.4, 0.5, 1.0);
    const double s0 = rng.Uniform(0, s_end + 20);
    const double lateral = side * rng.Uniform(3.8, 4.5);
    for (size_t i = 0; i < sc.ego.size(); ++i) a.track.push_back(OnPath(path, s0, lateral, kPi / 2, 0.0));
  }
}

// The arc length where the ego first stands still after t (the path's end when it never does).
double StopArc(const std::vector<EgoState>& ego, const Road& road, double t) {
  for (size_t i = 0; i < ego.size(); ++i) {
    if (ego[i].t_s > t && ego[i].speed_mps <= 0.01) return road.ego_s[i];
  }
  return road.s_end;
}

// A signal head at the light, 4.5 m to the right of the path.
Agent& AddLight(Scenario& sc, const Road& road, const char* category) {
  Agent& light = AddAgent(sc, category, "", 0.4, 0.4, 4.5);
  for (size_t i = 0; i < sc.ego.size(); ++i) light.track.push_back(OnPath(road.path, sc.light.s_m, -4.5, 0.0, 0.0));
  return light;
}

// A kTrafficLight scene: the braking time within the keyframes, the light where a red one makes
// the ego stop (2-4 m past its stop) and turning red kLightReaction_s before the braking, the
// green scene driven through it. Background agents are placed along the green path in both, so
// they say nothing of the colour.
Scenario SimulateTrafficLight(const ScenarioOptions& o, Rng& rng) {
  Scenario sc;
  sc.kind = ScenarioKind::kTrafficLight;
  Profile p = DrawProfile(sc.kind, rng);
  // Braking starts early enough that 6 s of keyframes (a clip's future) follow it.
  p.t1 = rng.Uniform(o.lead_in_s + 2.5, std::max(o.lead_in_s + 2.5, o.duration_s - o.lead_in_s - 6.5));
  Profile red = p, green = p;
  red.p2 = 1, green.p2 = 0;
  const std::vector<EgoState> red_ego = DriveEgo(sc.kind, red, o, sc.rate_hz);
  const Road red_road = RoadOf(red_ego);
  sc.light.red = p.p2 > 0;
  sc.light.brake_t_s = p.t1;
  sc.light.s_m = StopArc(red_ego, red_road, p.t1) + rng.Uniform(2.0, 4.0);
  sc.ego = sc.light.red ? red_ego : DriveEgo(sc.kind, green, o, sc.rate_hz);
  const Road road = sc.light.red ? red_road : RoadOf(sc.ego);
  const Road green_road = sc.light.red ? RoadOf(DriveEgo(sc.kind, green, o, sc.rate_hz)) : road;
  sc.ego_arc_m = road.ego_s;
  sc.light.red_t_s = p.t1 - kLightReaction_s;
  AddLight(sc, road, kGreenLightCategory).to_s = sc.light.red ? sc.light.red_t_s : 1e300;
  if (sc.light.red) AddLight(sc, road, kRedLightCategory).from_s = sc.light.red_t_s;
  for (int k = static_cast<int>(sc.agents.size()); k < o.num_agents; ++k) AddBackgroundAgent(sc, green_road, rng);
  sc.description = fmt::format("traffic light ({}), {} agents", sc.light.red ? "red" : "green", sc.agents.size());
  return sc;
}

}  // namespace

Scenario SimulateScenario(ScenarioKind kind, const ScenarioOptions& o, Rng& rng) {
  if (kind == ScenarioKind::kTrafficLight) return SimulateTrafficLight(o, rng);
  Scenario sc;
  sc.kind = kind;
  const Profile p = DrawProfile(kind, rng);
  sc.ego = DriveEgo(kind, p, o, sc.rate_hz);
  const Road road = RoadOf(sc.ego);
  sc.ego_arc_m = road.ego_s;
  AddScenarioAgent(sc, p, road, o, rng);
  for (int k = static_cast<int>(sc.agents.size()); k < o.num_agents; ++k) AddBackgroundAgent(sc, road, rng);
  sc.description = std::string(ScenarioName(kind)) + ", " + std::to_string(sc.agents.size()) + " agents";
  return sc;
}

double EgoArcAt(const Scenario& s, double t_s) {
  const double f = std::clamp(t_s * s.rate_hz, 0.0, static_cast<double>(s.ego_arc_m.size() - 1));
  const auto i = static_cast<size_t>(std::floor(f));
  if (i + 1 >= s.ego_arc_m.size()) return s.ego_arc_m.back();
  const double u = f - static_cast<double>(i);
  return s.ego_arc_m[i] + u * (s.ego_arc_m[i + 1] - s.ego_arc_m[i]);
}

EgoState EgoAt(const Scenario& s, double t_s) {
  const double f = std::clamp(t_s * s.rate_hz, 0.0, static_cast<double>(s.ego.size() - 1));
  const auto i = static_cast<size_t>(std::floor(f));
  if (i + 1 >= s.ego.size()) return s.ego.back();
  const double u = f - static_cast<double>(i);
  const EgoState& a = s.ego[i];
  const EgoState& b = s.ego[i + 1];
  auto lerp = [u](double x, double y) { return x + u * (y - x); };
  return {t_s, lerp(a.x, b.x), lerp(a.y, b.y), lerp(a.yaw, b.yaw), lerp(a.speed_mps, b.speed_mps),
          lerp(a.accel_mps2, b.accel_mps2), lerp(a.yaw_rate_rps, b.yaw_rate_rps)};
}

AgentState AgentAt(const Scenario& s, const Agent& a, double t_s) {
  const double f = std::clamp(t_s * s.rate_hz, 0.0, static_cast<double>(a.track.size() - 1));
  const auto i = static_cast<size_t>(std::floor(f));
  if (i + 1 >= a.track.size()) return a.track.back();
  const double u = f - static_cast<double>(i);
  const AgentState& p = a.track[i];
  const AgentState& q = a.track[i + 1];
  return {p.x + u * (q.x - p.x), p.y + u * (q.y - p.y), p.yaw + u * (q.yaw - p.yaw), p.speed_mps + u * (q.speed_mps - p.speed_mps)};
}

}  // namespace navidrive::synth
