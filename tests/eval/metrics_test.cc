// Hand-made trajectories with known answers for every metric, each worked out in the comments.
#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "eval/baselines.h"
#include "eval/bootstrap.h"
#include "eval/collision.h"
#include "eval/metrics.h"

namespace navidrive::eval {
namespace {

// Ground truth: waypoint i at (i + 1, 0).
std::array<double, 24> Gt() {
  std::array<double, 24> g{};
  for (int i = 0; i < 12; ++i) g[2 * i] = i + 1;
  return g;
}

// Three candidates against Gt():
//  A: y + 1 everywhere            -> errors all 1:            ADE 1,    FDE 1
//  B: x + 0.1 (i + 1)             -> errors 0.1, 0.2, ..., 1.2: ADE 0.1 * 78 / 12 = 0.65, FDE 1.2
//  C: exact except the 6 s point moved by (3, 4) -> error 5 at index 11: ADE 5 / 12, FDE 5
std::vector<double> Candidates() {
  const auto g = Gt();
  std::vector<double> c(3 * 24);
  for (int i = 0; i < 12; ++i) {
    c[2 * i] = g[2 * i];
    c[2 * i + 1] = 1.0;
    c[24 + 2 * i] = g[2 * i] + 0.1 * (i + 1);
    c[24 + 2 * i + 1] = 0;
    c[48 + 2 * i] = g[2 * i];
    c[48 + 2 * i + 1] = 0;
  }
  c[48 + 22] += 3;
  c[48 + 23] += 4;
  return c;
}

TEST(Metrics, MinAdePicksLowestMeanError) {
  const auto g = Gt();
  const auto c = Candidates();
  const ClipScore s = ScoreClip(g.data(), c.data(), 3, Selection::kMinAde);
  EXPECT_EQ(s.selected, 2);  // C: 5/12 = 0.4167 < 0.65 < 1
  EXPECT_NEAR(s.ade_m, 5.0 / 12, 1e-12);
  EXPECT_NEAR(s.fde_m, 5.0, 1e-12);
  const MetricRow m = PerClipMetrics(s, 2.0);
  EXPECT_NEAR(m[kAtTime1s], 0, 1e-12);
  EXPECT_NEAR(m[kAtTime6s], 5, 1e-12);
  EXPECT_EQ(m[kFailure], 1.0);  // 5 m > 2 m
  EXPECT_EQ(SelectionLabel(Selection::kMinAde, 3), "min_ade_of_3");
}

TEST(Metrics, MinFdePicksLowestFinalError) {
  const auto g = Gt();
  const auto c = Candidates();
  const ClipScore s = ScoreClip(g.data(), c.data(), 3, Selection::kMinFde);
  EXPECT_EQ(s.selected, 0);  // A: FDE 1 < 1.2 < 5
  EXPECT_NEAR(s.ade_m, 1.0, 1e-12);
  EXPECT_EQ(SelectionLabel(Selection::kMinFde, 6), "min_fde_of_6");
}

TEST(Metrics, SingleScoresFirstCandidate) {
  const auto g = Gt();
  const auto c = Candidates();
  const ClipScore s = ScoreClip(g.data(), c.data() + 24, 2, Selection::kSingle);  // B first
  EXPECT_EQ(s.selected, 0);
  const MetricRow m = PerClipMetrics(s, 2.0);
  // at-time: errors at indices 1, 3, 5, 11 = 0.2, 0.4, 0.6, 1.2
  EXPECT_NEAR(m[kAtTime1s], 0.2, 1e-12);
  EXPECT_NEAR(m[kAtTime2s], 0.4, 1e-12);
  EXPECT_NEAR(m[kAtTime3s], 0.6, 1e-12);
  EXPECT_NEAR(m[kAtTime6s], 1.2, 1e-12);
  EXPECT_NEAR(m[kAtTimeAvg], 0.4, 1e-12);  // (0.2 + 0.4 + 0.6) / 3
  // averaged: mean(0.1, 0.2) = 0.15; mean(0.1..0.4) = 0.25; mean(0.1..0.6) = 0.35
  EXPECT_NEAR(m[kAveraged1s], 0.15, 1e-12);
  EXPECT_NEAR(m[kAveraged2s], 0.25, 1e-12);
  EXPECT_NEAR(m[kAveraged3s], 0.35, 1e-12);
  EXPECT_NEAR(m[kAveragedAvg], 0.25, 1e-12);
  EXPECT_NEAR(m[kAde], 0.65, 1e-12);
  EXPECT_NEAR(m[kFde], 1.2, 1e-12);
  EXPECT_EQ(m[kFailure], 0.0);  // 1.2 m <= 2 m
  EXPECT_EQ(SelectionLabel(Selection::kMinAde, 1), "single");
}

TEST(Metrics, TiesKeepFirstCandidate) {
  const auto g = Gt();
  std::vector<double> c(48);
  for (int i = 0; i < 24; ++i) c[i] = c[24 + i] = g[i] + (i % 2 ? 0.5 : 0);
  EXPECT_EQ(ScoreClip(g.data(), c.data(), 2, Selection::kMinAde).selected, 0);
}

TEST(Metrics, SummaryIsMeanOverClips) {
  const auto g = Gt();
  const auto c = Candidates();
  std::vector<MetricRow> rows;
  rows.push_back(PerClipMetrics(ScoreClip(g.data(), c.data(), 1, Selection::kSingle), 2.0));       // A
  rows.push_back(PerClipMetrics(ScoreClip(g.data(), c.data() + 24, 1, Selection::kSingle), 2.0));  // B
  rows.push_back(PerClipMetrics(ScoreClip(g.data(), c.data() + 48, 1, Selection::kSingle), 2.0));  // C
  const Summary s = Summarize(rows);
  EXPECT_EQ(s.n, 3);
  EXPECT_NEAR(s.mean[kAtTime1s], (1 + 0.2 + 0) / 3, 1e-12);
  EXPECT_NEAR(s.mean[kAtTime6s], (1 + 1.2 + 5) / 3, 1e-12);
  EXPECT_NEAR(s.mean[kAde], (1 + 0.65 + 5.0 / 12) / 3, 1e-12);
  EXPECT_NEAR(s.mean[kFailure], 1.0 / 3, 1e-12);  // only C fails
  const std::vector<int64_t> subset = {1, 2};
  EXPECT_NEAR(Summarize(rows, &subset).mean[kFde], (1.2 + 5) / 2, 1e-12);
  EXPECT_EQ(Summarize({}).n, 0);
}

TEST(Metrics, ThreeFourFiveTriangle) {
  std::array<double, 24> g{}, p{};
  p[2] = 3;
  p[3] = 4;  // index 1 off by (3, 4)
  const ClipScore s = ScoreClip(g.data(), p.data(), 1, Selection::kSingle);
  EXPECT_DOUBLE_EQ(s.l2_m[1], 5.0);
  EXPECT_DOUBLE_EQ(s.ade_m, 5.0 / 12);
}

// A car at a constant 10 m/s forward and -2 m/s sideways whose keyframes come early and late:
// re-timed, the truth is where it was at 0.5, 1.0, ... s exactly (linear motion interpolates
// exactly), the 6 s one extrapolated since the last keyframe comes at 5.95 s.
TEST(NominalTimes, ConstantVelocityIsExactWhateverTheKeyframeTimes) {
  const double t[12] = {0.55, 1.05, 1.5, 1.95, 2.5, 3.0, 3.55, 4.0, 4.45, 5.0, 5.5, 5.95};
  double gt[24], out[24];
  for (int i = 0; i < 12; ++i) gt[2 * i] = 10 * t[i], gt[2 * i + 1] = -2 * t[i];
  ASSERT_TRUE(TruthAtNominalTimes(gt, t, out));
  for (int i = 0; i < 12; ++i) {
    EXPECT_NEAR(out[2 * i], 10 * 0.5 * (i + 1), 1e-12) << i;
    EXPECT_NEAR(out[2 * i + 1], -2 * 0.5 * (i + 1), 1e-12) << i;
  }
}

// By hand. Keyframes at 0.55 s (5.5, 1.1) and 1.05 s (10, 0): 0.5 s is 0.5 / 0.55 of the way from
// the origin to the first, (5.0, 1.0); 1.0 s is 0.45 / 0.5 of the way from the first to the
// second, (5.5 + 0.9 * 4.5, 1.1 - 0.9 * 1.1) = (9.55, 0.11). A keyframe on time (1.5 s) is
// itself. The last keyframe at 5.8 s (53, 0) after one at 5.5 s (50, 0): 6 s carries on at
// 3 m / 0.3 s, 53 + 2 = 55.
TEST(NominalTimes, InterpolatesBetweenTheKeyframesAroundEachTime) {
  const double t[12] = {0.55, 1.05, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 5.8};
  double gt[24] = {};
  const double x[12] = {5.5, 10, 14, 18, 22, 26, 30, 34, 38, 42, 50, 53};
  for (int i = 0; i < 12; ++i) gt[2 * i] = x[i];
  gt[1] = 1.1;
  double out[24];
  ASSERT_TRUE(TruthAtNominalTimes(gt, t, out));
  EXPECT_NEAR(out[0], 5.0, 1e-12);
  EXPECT_NEAR(out[1], 1.0, 1e-12);
  EXPECT_NEAR(out[2], 9.55, 1e-12);
  EXPECT_NEAR(out[3], 0.11, 1e-12);
  EXPECT_NEAR(out[4], 14.0, 1e-12);
  EXPECT_NEAR(out[20], 50.0, 1e-12);  // 5.5 s: the keyframe itself, not a mean of its neighbours
  EXPECT_NEAR(out[22], 55.0, 1e-12);
}

TEST(NominalTimes, RefusesTimesThatAreNotFiniteAndIncreasingFromZero) {
  double gt[24] = {}, out[24];
  std::fill(out, out + 24, -7.0);
  double t[12];
  for (int i = 0; i < 12; ++i) t[i] = 0.5 * (i + 1);
  t[0] = 0;  // not after the current keyframe
  EXPECT_FALSE(TruthAtNominalTimes(gt, t, out));
  t[0] = 0.5, t[5] = t[4];  // a repeated time
  EXPECT_FALSE(TruthAtNominalTimes(gt, t, out));
  t[5] = 3.0, t[11] = std::nan("");
  EXPECT_FALSE(TruthAtNominalTimes(gt, t, out));
  for (double v : out) EXPECT_EQ(v, -7.0);  // untouched
}

TEST(Baselines, ConstantVelocity) {
  double xy[24];
  ConstantVelocity(2.0, xy);
  for (int i = 0; i < 12; ++i) {
    EXPECT_DOUBLE_EQ(xy[2 * i], 2.0 * 0.5 * (i + 1));
    EXPECT_DOUBLE_EQ(xy[2 * i + 1], 0.0);
  }
}

TEST(Baselines, ConstantAccelerationStraight) {
  double xy[24];
  // x = v t + a t^2 / 2 with v = 2, a = 1: t = 1 -> 2.5; t = 6 -> 12 + 18 = 30.
  ConstantAccelYawRate(2.0, 1.0, 0.0, xy);
  EXPECT_NEAR(xy[2], 2.5, 1e-9);
  EXPECT_NEAR(xy[22], 30.0, 1e-9);
  EXPECT_NEAR(xy[23], 0.0, 1e-12);
}

TEST(Baselines, BrakingStopsInsteadOfReversing) {
  double xy[24];
  // v = 2, a = -1: stops at t = 2 after 2 * 2 - 2 ^ 2 / 2 = 2 m, then stays.
  ConstantAccelYawRate(2.0, -1.0, 0.0, xy);
  EXPECT_NEAR(xy[2], 1.5, 1e-9);  // t = 1: 2 - 0.5
  EXPECT_NEAR(xy[6], 2.0, 1e-9);  // t = 2
  EXPECT_NEAR(xy[22], 2.0, 1e-9);
}

TEST(Baselines, ConstantYawRateIsACircle) {
  double xy[24];
  // v = 1, w = 0.5: radius 2; at t = 1 s, angle 0.5 rad: x = 2 sin 0.5, y = 2 (1 - cos 0.5).
  ConstantAccelYawRate(1.0, 0.0, 0.5, xy);
  EXPECT_NEAR(xy[2], 2 * std::sin(0.5), 1e-6);
  EXPECT_NEAR(xy[3], 2 * (1 - std::cos(0.5)), 1e-6);
  // t = 6 s: angle 3 rad.
  EXPECT_NEAR(xy[22], 2 * std::sin(3.0), 1e-6);
  EXPECT_NEAR(xy[23], 2 * (1 - std::cos(3.0)), 1e-6);
}

TEST(Collision, SeparatingAxis) {
  const Box2 a{0, 0, 4, 2, 0};
  EXPECT_TRUE(BoxesOverlap(a, a));
  EXPECT_TRUE(BoxesOverlap(a, Box2{3.9, 0, 4, 2, 0}));
  EXPECT_FALSE(BoxesOverlap(a, Box2{4.1, 0, 4, 2, 0}));
  // A 2 x 2 square turned 45 degrees: half diagonal sqrt(2) = 1.414.
  EXPECT_FALSE(BoxesOverlap(a, Box2{3.5, 0, 2, 2, M_PI / 4}));  // left corner at x = 2.086 > 2
  EXPECT_TRUE(BoxesOverlap(a, Box2{3.3, 0, 2, 2, M_PI / 4}));   // left corner at x = 1.886 < 2
  // Near A's corner (2, 1): the axis-aligned bounding boxes overlap, the boxes do not
  // (|2 - 3| + |1 - 2.2| = 2.2 > 1.414, and no diamond corner is inside A).
  EXPECT_FALSE(BoxesOverlap(a, Box2{3.0, 2.2, 2, 2, M_PI / 4}));
  // Length is along the yaw: a 4 x 2 box turned 90 degrees spans y in [-2, 2].
  EXPECT_TRUE(BoxesOverlap(Box2{0, 0, 4, 2, M_PI / 2}, Box2{0, 2.9, 2, 2, 0}));
  EXPECT_FALSE(BoxesOverlap(Box2{0, 0, 4, 2, 0}, Box2{0, 2.9, 2, 2, 0}));
}

TEST(Collision, HeadingsFromConsecutiveWaypoints) {
  double xy[24] = {0};
  xy[0] = 1;  // (1, 0): heading 0
  xy[2] = 1;
  xy[3] = 1;  // (1, 1): heading 90 degrees
  xy[4] = 1;
  xy[5] = 1.01;  // 1 cm step: keeps 90 degrees
  for (int i = 3; i < 12; ++i) xy[2 * i] = 1, xy[2 * i + 1] = 1.01;
  const auto h = HeadingsFromWaypoints(xy);
  EXPECT_NEAR(h[0], 0, 1e-12);
  EXPECT_NEAR(h[1], M_PI / 2, 1e-12);
  EXPECT_NEAR(h[2], M_PI / 2, 1e-12);
  EXPECT_NEAR(h[11], M_PI / 2, 1e-12);
}

TEST(Collision, MaskUsesTheAgentsOfTheSameFutureFrame) {
  double xy[24];
  ConstantVelocity(2.0, xy);  // waypoint i at (i + 1, 0)
  std::vector<AgentBox> agents = {
      {0, {2, 0, 4, 2, 0}},   // current frame: never counted
      {2, {2, 0, 4, 2, 0}},   // frame 2 = waypoint 1 at (2, 0): hit
      {5, {20, 0, 4, 2, 0}},  // far away
      {7, {7, 2.0, 4, 1.5, 0}},  // waypoint 6 at (7, 0); ego half width 0.925 + 0.75 < 2: miss
      {8, {8, 1.6, 4, 1.5, 0}},  // 0.925 + 0.75 = 1.675 > 1.6: hit at waypoint 7
  };
  const uint16_t m = CollisionMask(xy, agents.data(), static_cast<int64_t>(agents.size()));
  EXPECT_EQ(m, (1u << 1) | (1u << 7));
}

TEST(Collision, GroundTruthCollisionsAreMasked) {
  CollisionSummary s;
  AddCollision(0b000010, 0b000000, &s);  // collides at step 1
  AddCollision(0b100010, 0b000010, &s);  // step 1 masked (GT collides there), collides at step 5
  AddCollision(0b000000, 0b000000, &s);
  EXPECT_EQ(s.clips, 3);
  EXPECT_EQ(s.valid[1], 2);
  EXPECT_EQ(s.masked[1], 1);
  EXPECT_DOUBLE_EQ(s.AtTime(1), 0.5);        // 1 hit of 2 unmasked
  EXPECT_DOUBLE_EQ(s.AtTime(5), 1.0 / 3);    // 1 of 3
  EXPECT_DOUBLE_EQ(s.Averaged(1), 0.25);     // (0 + 0.5) / 2
  EXPECT_DOUBLE_EQ(s.Averaged(5), (0.5 + 1.0 / 3) / 6);
}

TEST(Bootstrap, ConstantValuesGiveAPointInterval) {
  std::vector<double> v(50, 1.25);
  const auto ci = BootstrapMeanCI(v.data(), 50, 1, 200, 7);
  EXPECT_DOUBLE_EQ(ci[0].lo, 1.25);
  EXPECT_DOUBLE_EQ(ci[0].hi, 1.25);
}

TEST(Bootstrap, IntervalCoversTheMeanAndIsSeeded) {
  std::vector<double> v;
  Rng rng = BootstrapRng(3);
  for (int i = 0; i < 400; ++i) v.push_back(static_cast<double>(rng.Below(1000)) / 1000.0);
  double mean = 0;
  for (double x : v) mean += x;
  mean /= v.size();
  const auto a = BootstrapMeanCI(v.data(), 400, 1, 500, 11);
  const auto b = BootstrapMeanCI(v.data(), 400, 1, 500, 11);
  EXPECT_LT(a[0].lo, mean);
  EXPECT_GT(a[0].hi, mean);
  // The same resampling written again in Python (splitmix64 from the seed's state, the high word
  // of the product as the draw, numpy's linear-interpolation percentiles) gives these bounds.
  EXPECT_DOUBLE_EQ(a[0].lo, 0.46591337499999996);
  EXPECT_DOUBLE_EQ(a[0].hi, 0.5212446250000001);
  // And normal theory agrees: sample sd 0.2846, so 2 x 1.96 x 0.2846 / 20 = 0.0558 wide at 95 %
  // (a 90 % interval would be 0.0468, outside this tolerance).
  double ss = 0;
  for (double x : v) ss += (x - mean) * (x - mean);
  const double sd = std::sqrt(ss / (v.size() - 1));
  EXPECT_NEAR(a[0].hi - a[0].lo, 2 * 1.96 * sd / 20, 0.003);
  EXPECT_EQ(a[0].lo, b[0].lo);
  EXPECT_EQ(a[0].hi, b[0].hi);
}

TEST(Bootstrap, PairedComparison) {
  std::vector<double> a, b;
  Rng rng = BootstrapRng(5);
  for (int i = 0; i < 200; ++i) {
    const double base = static_cast<double>(rng.Below(1000)) / 100.0;
    a.push_back(base);
    b.push_back(base + 0.5 + static_cast<double>(rng.Below(100)) / 1000.0);  // b worse by 0.5..0.6
  }
  const PairedComparison c = PairedBootstrap(a, b, 1000, 1);
  EXPECT_EQ(c.n, 200);
  EXPECT_LT(c.mean_diff, -0.5);
  EXPECT_GT(c.mean_diff, -0.6);
  EXPECT_LT(c.ci.hi, 0);
  EXPECT_DOUBLE_EQ(c.p_value, 1.0 / 1001);  // no resample as far from 0 as observed: (0 + 1) / (1000 + 1)
  const PairedComparison same = PairedBootstrap(a, a, 1000, 1);
  EXPECT_DOUBLE_EQ(same.mean_diff, 0);
  EXPECT_DOUBLE_EQ(same.p_value, 1.0);
}

}  // namespace
}  // namespace navidrive::eval
