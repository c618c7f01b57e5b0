#include "navi/grounded.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <fmt/core.h>

#include "navi/prompt.h"
#include "navi/sections.h"

namespace navidrive::navi {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kFrameDtS = 0.5;  // keyframes are 2 Hz

bool StartsWith(const std::string& s, std::string_view prefix) { return s.rfind(prefix, 0) == 0; }

std::string Article(const std::string& noun) {
  return (!noun.empty() && std::string_view("aeiou").find(noun[0]) != std::string_view::npos) ? "an" : "a";
}

std::string DescribeAgent(const AgentObservation& a) {
  std::string motion;
  if (a.motion_known) motion = a.moving ? "moving " : (a.is_obstacle ? "" : "stopped ");
  std::string s = fmt::format("{} {}{} {} at {:.0f} m", Article(motion.empty() ? a.kind : motion), motion, a.kind,
                              a.direction, a.distance_m);
  if (a.moving) s += fmt::format(", {} at {:.1f} m/s", a.heading, a.speed_mps);
  if (a.in_path) s += ", in the ego's path";
  return s;
}

}  // namespace

std::string AgentKind(const std::string& c) {
  if (StartsWith(c, "human.pedestrian")) return "pedestrian";
  if (c == "vehicle.car") return "car";
  if (c == "vehicle.truck") return "truck";
  if (StartsWith(c, "vehicle.bus")) return "bus";
  if (c == "vehicle.trailer") return "trailer";
  if (c == "vehicle.construction") return "construction vehicle";
  if (c == "vehicle.emergency.ambulance") return "ambulance";
  if (c == "vehicle.emergency.police") return "police car";
  if (c == "vehicle.bicycle") return "cyclist";
  if (c == "vehicle.motorcycle") return "motorcyclist";
  if (c == "movable_object.barrier") return "barrier";
  if (c == "movable_object.trafficcone") return "traffic cone";
  if (c == "movable_object.pushable_pullable") return "pushable object";
  if (c == "movable_object.debris") return "debris";
  if (c == "static_object.bicycle_rack") return "bicycle rack";
  if (c == "animal") return "animal";
  if (StartsWith(c, "vehicle.")) return "vehicle";
  if (c == "static_object.traffic_light.red") return "red traffic light";
  if (c == "static_object.traffic_light.green") return "green traffic light";
  return c.empty() ? "object" : c;
}

std::string DirectionName(double x, double y) {
  const double b = std::atan2(y, x) * 180.0 / kPi;
  const double a = std::fabs(b);
  if (a <= 22.5) return "ahead";
  if (a > 157.5) return "behind";
  const char* side = b > 0 ? "left" : "right";
  if (a <= 67.5) return fmt::format("front-{}", side);
  if (a <= 112.5) return side;
  return fmt::format("rear-{}", side);
}

namespace {

// What the ego's path is at `a`: the arc the ego is on now (constant speed and yaw rate: past
// information only), a straight corridor when it is not turning.
bool InPath(const Agent& a, const AgentObservation& ob, const ClipInput& clip, const GroundedOptions& o) {
  const double half = ob.is_pedestrian ? o.pedestrian_path_half_width_m : o.lane_half_width_m;
  const bool turning_now = clip.speed_mps >= 1.0 && std::fabs(clip.yaw_rate_rps) > o.yaw_rate_threshold_rps;
  double lateral = a.y;
  if (turning_now) {
    const double radius = clip.speed_mps / clip.yaw_rate_rps;  // centre at (0, radius)
    lateral = std::hypot(a.x, a.y - radius) - std::fabs(radius);
  }
  return a.x > 0 && std::fabs(lateral) < half && !ob.is_obstacle && ob.light.empty();
}

// Speed and heading from the agent's box half a second later.
void SetMotion(const Agent& a, const Agent& next, const GroundedOptions& o, AgentObservation* ob) {
  const double vx = (next.x - a.x) / kFrameDtS, vy = (next.y - a.y) / kFrameDtS;
  ob->motion_known = true;
  ob->speed_mps = std::hypot(vx, vy);
  ob->moving = ob->speed_mps > o.moving_speed_mps;
  if (!ob->moving) return;
  const double h = std::fabs(std::atan2(vy, vx)) * 180.0 / kPi;
  ob->heading = h < 45.0   ? "travelling the same way"
                : h > 135.0 ? (a.x > 0 ? "oncoming" : "travelling the opposite way")
                : vy < 0    ? "crossing from left to right"
                            : "crossing from right to left";
}

AgentObservation Observe(const Agent& a, const Agent* next, const ClipInput& clip, const GroundedOptions& o) {
  AgentObservation ob;
  ob.kind = AgentKind(a.category);
  ob.x = a.x, ob.y = a.y;
  ob.distance_m = std::hypot(a.x, a.y);
  ob.direction = DirectionName(a.x, a.y);
  ob.is_pedestrian = StartsWith(a.category, "human.pedestrian");
  ob.is_cyclist = a.category == "vehicle.bicycle" || a.category == "vehicle.motorcycle";
  ob.is_vehicle = StartsWith(a.category, "vehicle.");
  if (StartsWith(a.category, "static_object.traffic_light.")) ob.light = a.category.substr(28);
  ob.is_obstacle = ob.light.empty() && (StartsWith(a.category, "movable_object") || StartsWith(a.category, "static_object"));
  if (next) SetMotion(a, *next, o, &ob);
  ob.in_path = InPath(a, ob, clip, o);
  return ob;
}

// Every frame-0 agent, nearest first.
std::vector<AgentObservation> ObserveAgents(const ClipInput& clip, const GroundedOptions& o) {
  std::map<std::string, const Agent*> next;  // frame-1 boxes by instance
  for (const Agent& a : clip.agents) {
    if (a.frame == 1) next.emplace(a.instance_token, &a);
  }
  std::vector<AgentObservation> observed;
  for (const Agent& a : clip.agents) {
    if (a.frame != 0) continue;
    auto it = next.find(a.instance_token);
    observed.push_back(Observe(a, it == next.end() ? nullptr : it->second, clip, o));
  }
  std::stable_sort(observed.begin(), observed.end(),
                   [](const AgentObservation& a, const AgentObservation& b) { return a.distance_m < b.distance_m; });
  return observed;
}

bool EgoStopped(const ClipInput& clip, const GroundedOptions& o) { return clip.speed_mps < o.ego_stopped_mps; }

std::string DescribeEgo(const ClipInput& clip, const GroundedOptions& o) {
  const double v = clip.speed_mps, ax = clip.accel_mps2[0], w = clip.yaw_rate_rps;
  const bool ego_stopped = EgoStopped(clip, o);
  std::string ego = ego_stopped ? std::string("The ego vehicle is stationary")
                                : fmt::format("The ego vehicle is driving at {:.1f} m/s ({:.0f} km/h)", v, v * 3.6);
  if (ax > o.accel_threshold_mps2) {
    ego += fmt::format(", accelerating at {:.1f} m/s^2", ax);
  } else if (ax < -o.accel_threshold_mps2) {
    ego += fmt::format(", braking at {:.1f} m/s^2", -ax);
  } else if (!ego_stopped) {
    ego += " at a steady speed";
  }
  if (!ego_stopped && std::fabs(w) > o.yaw_rate_threshold_rps) {
    ego += fmt::format(", turning {} (yaw rate {:.2f} rad/s)", w > 0 ? "left" : "right", w);
  } else if (!ego_stopped) {
    ego += ", heading straight";
  }
  return ego + ".";
}

// The nearest road users, always including the nearest two in the path (what the action
// depends on), in distance order.
std::vector<std::string> DescribeNearest(const std::vector<AgentObservation>& observed, int max_agents) {
  std::vector<bool> pick(observed.size(), false);
  int picked = 0, in_path = 0;
  for (size_t i = 0; i < observed.size(); ++i) {
    if (observed[i].in_path && in_path < 2 && picked < max_agents) pick[i] = true, ++in_path, ++picked;
  }
  for (size_t i = 0; i < observed.size() && picked < max_agents; ++i) {
    if (!pick[i] && !observed[i].is_obstacle) pick[i] = true, ++picked;
  }
  std::vector<std::string> described;
  for (size_t i = 0; i < observed.size(); ++i) {
    if (pick[i]) described.push_back(DescribeAgent(observed[i]));
  }
  return described;
}

// The nearest traffic light ahead of the ego that governs its lane, if any.
const AgentObservation* LightAhead(const std::vector<AgentObservation>& observed, const GroundedOptions& o) {
  for (const AgentObservation& a : observed) {
    if (!a.light.empty() && a.x > 0 && std::fabs(a.y) < o.light_lateral_m && a.distance_m < o.light_range_m) return &a;
  }
  return nullptr;
}

std::string DescribeScene(const ClipInput& clip, const std::vector<AgentObservation>& observed,
                          const GroundedOptions& o) {
  const AgentObservation* light = LightAhead(observed, o);
  std::vector<AgentObservation> others;  // the light is described on its own
  for (const AgentObservation& a : observed) {
    if (a.light.empty()) others.push_back(a);
  }
  const std::vector<std::string> described = DescribeNearest(others, o.max_agents);
  int obstacles = 0, road_users = 0;
  for (const AgentObservation& a : others) (a.is_obstacle ? obstacles : road_users) += 1;
  std::string scene =
      light ? fmt::format(" The traffic light ahead is {}, {:.0f} m away.", light->light, light->distance_m) : "";
  if (!clip.has_agents) {
    scene += " No annotations are available for this clip.";
  } else if (described.empty()) {
    scene += " No road users are annotated nearby.";
  } else {
    scene += " Nearby: ";
    for (size_t i = 0; i < described.size(); ++i) scene += (i ? "; " : "") + described[i];
    scene += ".";
    if (road_users > static_cast<int>(described.size())) {
      scene += fmt::format(" {} more road users are farther away.", road_users - static_cast<int>(described.size()));
    }
  }
  if (obstacles > 0) scene += fmt::format(" {} static obstacle{} (barriers, cones) nearby.", obstacles, obstacles == 1 ? "" : "s");
  return scene;
}

// What the Action and Reasoning sections are written from.
struct Situation {
  const ClipInput& clip;
  const GroundedOptions& o;
  const AgentObservation* pedestrian = nullptr;  // in the path within pedestrian_range_m
  const AgentObservation* lead = nullptr;        // vehicle in the path within lead_range_m
  const AgentObservation* light = nullptr;       // LightAhead
  std::string route{};                           // CommandText of the command
  bool turning = false;                          // the command is a left or right one
  std::string then_route{};                      // ", then <route> as the route requires" when turning
};

struct Decision {
  std::string action, reasoning;
};

Decision YieldToPedestrian(const Situation& s) {
  const AgentObservation& p = *s.pedestrian;
  if (p.distance_m < s.o.pedestrian_stop_m) {
    return {fmt::format("Stop and yield to the pedestrian ahead at {:.0f} m; proceed only once the path is clear{}.",
                        p.distance_m, s.then_route),
            fmt::format("A pedestrian is in the ego's path {:.0f} m ahead, closer than the {:.0f} m needed to pass "
                        "safely at {:.1f} m/s, so the ego must stop; vulnerable road users take priority over the "
                        "route command ({}).",
                        p.distance_m, s.o.pedestrian_stop_m, s.clip.speed_mps, command::CommandName(s.clip.command))};
  }
  return {fmt::format("Slow down and yield to the pedestrian ahead at {:.0f} m, ready to stop{}.", p.distance_m,
                      s.then_route),
          fmt::format("A pedestrian is in or near the ego's path {:.0f} m ahead; slowing keeps the option to stop "
                      "before reaching them, while the route command is to {}.",
                      p.distance_m, s.route)};
}

Decision StopBehindLead(const Situation& s) {
  const AgentObservation& lead = *s.lead;
  const command::Command cmd = s.clip.command;
  return {fmt::format("Slow down and stop behind the stopped {} ahead at {:.0f} m, keeping a safe gap{}.", lead.kind,
                      lead.distance_m, s.then_route),
          fmt::format("The {} ahead in the ego's lane is stationary {:.0f} m away, so the ego cannot continue at "
                      "{:.1f} m/s and must come to a stop behind it{}.",
                      lead.kind, lead.distance_m, s.clip.speed_mps,
                      cmd == command::Command::kDecelerateStop
                          ? ", which matches the command to decelerate and stop"
                          : fmt::format("; the route command ({}) resumes once it moves", command::CommandName(cmd)))};
}

Decision StopAtRedLight(const Situation& s) {
  const AgentObservation& l = *s.light;
  if (EgoStopped(s.clip, s.o)) {
    return {fmt::format("Remain stopped at the red traffic light {:.0f} m ahead until it turns green.", l.distance_m),
            "The traffic light ahead is red, so the ego must wait at the stop line whatever the route command."};
  }
  return {fmt::format("Decelerate and stop at the red traffic light ahead at {:.0f} m, before the stop line.",
                      l.distance_m),
          fmt::format("The traffic light ahead is red, {:.0f} m away: at {:.1f} m/s the ego must start braking to stop "
                      "before the line, whatever the route command ({}).",
                      l.distance_m, s.clip.speed_mps, command::CommandName(s.clip.command))};
}

Decision GoOnGreen(const Situation& s) {
  const AgentObservation& l = *s.light;
  return {fmt::format("Proceed through the green traffic light ahead at {:.0f} m at a steady speed{}.", l.distance_m,
                      s.then_route),
          fmt::format("The traffic light ahead is green, so the ego keeps its right of way and need not brake; the "
                      "route command is to {}.",
                      s.route)};
}

Decision DecelerateAndStop(const Situation& s) {
  const bool braking = s.clip.accel_mps2[0] < -s.o.accel_threshold_mps2;
  return {EgoStopped(s.clip, s.o) ? "Remain stopped and wait until it is appropriate to move."
                                  : "Decelerate smoothly and come to a stop.",
          fmt::format("The command is to decelerate and stop{}; {}.", braking ? ", and the ego is already braking" : "",
                      s.lead ? fmt::format("the {} ahead at {:.0f} m leaves room to stop smoothly", s.lead->kind,
                                           s.lead->distance_m)
                             : "no road user blocks the path, so the stop can be gentle")};
}

Decision Turn(const Situation& s) {
  using command::Command;
  const Command cmd = s.clip.command;
  const double w = s.clip.yaw_rate_rps, threshold = s.o.yaw_rate_threshold_rps;
  const bool hard = cmd == Command::kHardLeft || cmd == Command::kHardRight;
  const std::string side = (cmd == Command::kHardLeft || cmd == Command::kSlightLeft) ? "left" : "right";
  Decision d;
  d.action = hard ? fmt::format("Turn {} at a moderate speed", side)
                  : fmt::format("Bear slightly {}, following the road", side);
  if (s.lead) {
    d.action += fmt::format(", following the {} ahead at {:.0f} m at a safe distance", s.lead->kind, s.lead->distance_m);
  }
  d.action += ".";
  const bool already = (side == "left" && w > threshold) || (side == "right" && w < -threshold);
  d.reasoning = fmt::format("The route command is to {}{}; {}.", s.route,
                            already ? fmt::format(" and the ego is already turning {}", side) : "",
                            s.lead ? fmt::format("the {} ahead is {}, so keeping a gap to it is enough", s.lead->kind,
                                                 s.lead->moving ? "moving" : "not blocking the turn")
                                   : "no road user blocks the path");
  return d;
}

Decision KeepStraight(const Situation& s) {
  if (s.lead) {
    return {fmt::format("Keep straight and follow the {} ahead at {:.0f} m at a safe distance, matching its speed.",
                        s.lead->kind, s.lead->distance_m),
            fmt::format("The route goes straight and the {} ahead {}; following it keeps a safe gap without "
                        "unnecessary braking.",
                        s.lead->kind, s.lead->moving ? "is moving" : "is far enough away not to require a stop")};
  }
  return {EgoStopped(s.clip, s.o) ? "Pull away and keep straight, accelerating gently."
                                  : "Keep straight and maintain a steady speed.",
          "The route goes straight and no road user is in the ego's path, so there is no reason to brake."};
}

// Safety first (a pedestrian, then a stopped lead vehicle), then the route command.
Decision Decide(const ClipInput& clip, const std::vector<AgentObservation>& observed, const GroundedOptions& o) {
  Situation s{clip, o};
  for (const AgentObservation& a : observed) {
    if (!s.pedestrian && a.is_pedestrian && a.in_path && a.distance_m < o.pedestrian_range_m) s.pedestrian = &a;
    if (!s.lead && a.is_vehicle && a.in_path && a.distance_m < o.lead_range_m) s.lead = &a;
  }
  s.light = LightAhead(observed, o);
  s.route = std::string(CommandText(clip.command));
  s.turning = clip.command != command::Command::kKeepStraight && clip.command != command::Command::kDecelerateStop;
  s.then_route = s.turning ? fmt::format(", then {} as the route requires", s.route) : "";
  if (s.pedestrian) return YieldToPedestrian(s);
  if (s.lead && s.lead->motion_known && !s.lead->moving && s.lead->distance_m < o.stop_gap_m) return StopBehindLead(s);
  if (s.light && s.light->light == "red") return StopAtRedLight(s);
  if (s.light && s.lead == nullptr && clip.command != command::Command::kDecelerateStop) return GoOnGreen(s);
  if (clip.command == command::Command::kDecelerateStop) return DecelerateAndStop(s);
  if (s.turning) return Turn(s);
  return KeepStraight(s);
}

}  // namespace

GroundedReply RunGrounded(const ClipInput& clip, const GroundedOptions& o) {
  GroundedReply r;
  r.observed = ObserveAgents(clip, o);
  r.perception = DescribeEgo(clip, o) + DescribeScene(clip, r.observed, o);
  Decision d = Decide(clip, r.observed, o);
  r.action = std::move(d.action);
  r.reasoning = std::move(d.reasoning);
  r.text = FormatSections(r.perception, r.action, r.reasoning);
  return r;
}

}  // namespace navidrive::navi
