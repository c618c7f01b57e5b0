// Collision of the planned ego box with the annotated agents, as ST-P3 / UniAD / VAD measure it
// in open loop: the ego is a 1.85 m x 4.084 m box centred on each future waypoint and oriented
// along the heading of the segment from the previous waypoint (the origin before the first); each
// agent is its annotated box at the same future keyframe; overlap is tested on oriented boxes
// with the separating axis theorem. Steps where the ground-truth trajectory itself collides (an
// annotation artefact, or an agent that the ego's real box touches) are masked out of both the
// numerator and the denominator.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "eval/metrics.h"

namespace navidrive::eval {

inline constexpr double kEgoWidthM = 1.85;
inline constexpr double kEgoLengthM = 4.084;

struct Box2 {
  double cx = 0, cy = 0;
  double length = 0;  // along the heading
  double width = 0;   // across it
  double yaw = 0;
};

bool BoxesOverlap(const Box2& a, const Box2& b);

// Heading of each waypoint from the segment that reaches it; a segment shorter than
// min_step_m (a stopped car) keeps the previous heading (0 before the first).
std::array<double, kNumFuture> HeadingsFromWaypoints(const double* xy, double min_step_m = 0.05);

struct AgentBox {
  int8_t frame = 0;  // 0 = current keyframe, 1..12 = future keyframe = waypoint frame - 1
  Box2 box;
  double z = 0, height = 0;  // for 3D export only
};

// Bit i set when the ego box at waypoint i overlaps any agent of frame i + 1.
uint16_t CollisionMask(const double* xy, const AgentBox* agents, int64_t num_agents);

struct CollisionSummary {
  int64_t clips = 0;                         // clips scored (with an agents column)
  std::array<int64_t, kNumFuture> valid{};   // clips whose step i is not masked
  std::array<int64_t, kNumFuture> hits{};    // ... and whose prediction collides there
  std::array<int64_t, kNumFuture> masked{};  // clips whose ground truth collides at step i
  double AtTime(int step) const { return valid[step] ? static_cast<double>(hits[step]) / valid[step] : 0.0; }
  // Mean of the per-step rates over steps 0..step (the averaged convention).
  double Averaged(int step) const;
};

// Steps from num_steps on (a 3 s planner's missing waypoints) are not counted at all.
void AddCollision(uint16_t pred_mask, uint16_t gt_mask, CollisionSummary* s, int num_steps = kNumFuture);

}  // namespace navidrive::eval
