#include "eval/collision.h"

#include <cmath>

namespace navidrive::eval {

namespace {

struct Corners {
  double x[4], y[4];
};

Corners CornersOf(const Box2& b) {
  const double c = std::cos(b.yaw), s = std::sin(b.yaw);
  const double hl = 0.5 * b.length, hw = 0.5 * b.width;
  const double lx[4] = {hl, hl, -hl, -hl};
  const double ly[4] = {hw, -hw, -hw, hw};
  Corners k;
  for (int i = 0; i < 4; ++i) {
    k.x[i] = b.cx + c * lx[i] - s * ly[i];
    k.y[i] = b.cy + s * lx[i] + c * ly[i];
  }
  return k;
}

// True when the projections of both boxes on axis (ax, ay) are disjoint.
bool Separated(const Corners& a, const Corners& b, double ax, double ay) {
  double amin = INFINITY, amax = -INFINITY, bmin = INFINITY, bmax = -INFINITY;
  for (int i = 0; i < 4; ++i) {
    const double pa = a.x[i] * ax + a.y[i] * ay;
    const double pb = b.x[i] * ax + b.y[i] * ay;
    amin = std::min(amin, pa);
    amax = std::max(amax, pa);
    bmin = std::min(bmin, pb);
    bmax = std::max(bmax, pb);
  }
  return amax < bmin || bmax < amin;
}

}  // namespace

bool BoxesOverlap(const Box2& a, const Box2& b) {
  // Cheap reject on the circumscribed circles first.
  const double ra = 0.5 * std::hypot(a.length, a.width), rb = 0.5 * std::hypot(b.length, b.width);
  const double dx = a.cx - b.cx, dy = a.cy - b.cy;
  if (dx * dx + dy * dy > (ra + rb) * (ra + rb)) return false;
  const Corners ca = CornersOf(a), cb = CornersOf(b);
  const double axes[4] = {a.yaw, a.yaw + M_PI_2, b.yaw, b.yaw + M_PI_2};
  for (double th : axes) {
    if (Separated(ca, cb, std::cos(th), std::sin(th))) return false;
  }
  return true;
}

std::array<double, kNumFuture> HeadingsFromWaypoints(const double* xy, double min_step_m) {
  std::array<double, kNumFuture> h{};
  double px = 0, py = 0, prev = 0;
  for (int i = 0; i < kNumFuture; ++i) {
    const double dx = xy[2 * i] - px, dy = xy[2 * i + 1] - py;
    if (dx * dx + dy * dy >= min_step_m * min_step_m) prev = std::atan2(dy, dx);
    h[i] = prev;
    px = xy[2 * i];
    py = xy[2 * i + 1];
  }
  return h;
}

uint16_t CollisionMask(const double* xy, const AgentBox* agents, int64_t num_agents) {
  const auto headings = HeadingsFromWaypoints(xy);
  uint16_t mask = 0;
  for (int64_t j = 0; j < num_agents; ++j) {
    const int step = agents[j].frame - 1;
    if (step < 0 || step >= kNumFuture || (mask >> step & 1)) continue;
    const Box2 ego{xy[2 * step], xy[2 * step + 1], kEgoLengthM, kEgoWidthM, headings[step]};
    if (BoxesOverlap(ego, agents[j].box)) mask |= static_cast<uint16_t>(1u << step);
  }
  return mask;
}

double CollisionSummary::Averaged(int step) const {
  double acc = 0;
  for (int i = 0; i <= step; ++i) acc += AtTime(i);
  return acc / (step + 1);
}

void AddCollision(uint16_t pred_mask, uint16_t gt_mask, CollisionSummary* s, int num_steps) {
  ++s->clips;
  for (int i = 0; i < num_steps; ++i) {
    if (gt_mask >> i & 1) {
      ++s->masked[i];
      continue;
    }
    ++s->valid[i];
    if (pred_mask >> i & 1) ++s->hits[i];
  }
}

}  // namespace navidrive::eval
