// Consensus of sampled candidates (consensus.h), every expectation by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "driver/sample/consensus.h"

namespace navidrive::driver {
namespace {

TEST(Consensus, MedianThenClusterMeansLargestFirst) {
  // seven constant-offset trajectories: x = 0, 0.2, 0.6, 1 (one mode), 10, 10.4 (another) and a
  // wild 300, y = 1
  auto shifted = [](double x) {
    Pairs p{};
    for (int i = 0; i < 12; ++i) p[2 * i] = x + i, p[2 * i + 1] = 1;
    return p;
  };
  const std::vector<Pairs> s = {shifted(0),  shifted(10),  shifted(0.2), shifted(300),
                                shifted(0.6), shifted(10.4), shifted(1)};
  EXPECT_NEAR(MeanPairDistance(s[0], s[5]), 10.4, 1e-12);
  const auto c = ConsensusCandidates(s, 3);
  ASSERT_EQ(c.size(), 3u);
  // by hand: the median 1 (the mean, 46.03, would follow the 300); seeds 300 (farthest from 1),
  // then 10.4 (farthest from {1, 300}); 0..1 stay with the median, 10 and 10.4 make 10.2 (two
  // samples) and 300 is alone: 10.2 before 300
  for (int i = 0; i < 12; ++i) {
    EXPECT_NEAR(c[0][2 * i], 1 + i, 1e-12);
    EXPECT_NEAR(c[1][2 * i], 10.2 + i, 1e-12);
    EXPECT_NEAR(c[2][2 * i], 300 + i, 1e-12);
    EXPECT_NEAR(c[1][2 * i + 1], 1.0, 1e-12);
  }
  EXPECT_EQ(ConsensusCandidates(s, 12).size(), 8u);  // the median and no more clusters than samples
  EXPECT_EQ(ConsensusCandidates(s, 1).size(), 1u);
  EXPECT_TRUE(ConsensusCandidates({}, 6).empty());
  // an even count: the mean of the two middle values
  const auto two = ConsensusCandidates({shifted(0), shifted(1), shifted(3), shifted(7)}, 1);
  EXPECT_NEAR(two[0][0], 2.0, 1e-12);
  EXPECT_NEAR(two[0][22], 13.0, 1e-12);
}

// Candidate 0 is a center of the k-means, so the samples near it are its own and the two other
// candidates go to the outer modes. Offsets 0, 0.2 | 5, 5.2, 5.4 | 10, 10.6; by hand: median
// 5.2; seeds the sample farthest from it (10.6), then the one farthest from {5.2, 10.6} (0); 5..5.4
// stay with the median, so the centers become 10.3 and 0.1, two samples each (tie: seeded first).
TEST(Consensus, MedianIsAFixedCenter) {
  auto shifted = [](double x) {
    Pairs p{};
    for (int i = 0; i < 12; ++i) p[2 * i] = x + 2 * i, p[2 * i + 1] = -x;
    return p;
  };
  const std::vector<Pairs> s = {shifted(0),   shifted(0.2), shifted(5),   shifted(5.2),
                                shifted(5.4), shifted(10),  shifted(10.6)};
  const auto c = ConsensusCandidates(s, 3);
  ASSERT_EQ(c.size(), 3u);
  for (int i = 0; i < 12; ++i) {
    EXPECT_NEAR(c[0][2 * i], 5.2 + 2 * i, 1e-12);
    EXPECT_NEAR(c[1][2 * i], 10.3 + 2 * i, 1e-12);
    EXPECT_NEAR(c[2][2 * i], 0.1 + 2 * i, 1e-12);
    EXPECT_NEAR(c[2][2 * i + 1], -0.1, 1e-12);
  }
}

// Risk selection against the clusters, by hand. p(a, b): x = a at waypoints 1..6 and b at 7..12,
// y = 0, so ADE = (|da| + |db|) / 2 and the at-time charge (waypoints 2, 4, 6) = |da|. Samples
// s0 p(2,20), s1 p(0,10), s2 p(0,10), s3 p(6,10), s4 p(6,0): the median is p(2,10); ADE to it
// 5, 1, 1, 2, 7, so the k-means seeds s4, and nothing else joins it: the clusters give p(6,0).
// Charges with {median, p(6,0)}: s4 may not match the cluster of itself alone, so everyone
// takes the median: 0 + 2 + 2 + 4 + 4 = 12, 2.4 per sample. With {median, s3 = p(6,10)}: s4
// finds s3 nearer (ADE 5) than the median (7) and pays 0, s3 may not match itself and pays 4:
// 0 + 2 + 2 + 4 + 0 = 8, 1.6 — the lowest (s1 or s2: 2.0, s0 or s4: 2.4), and no swap improves it.
TEST(Consensus, RiskSelectionByHand) {
  auto p = [](double a, double b) {
    Pairs t{};
    for (int i = 0; i < 12; ++i) t[2 * i] = i < 6 ? a : b;
    return t;
  };
  const std::vector<Pairs> s = {p(2, 20), p(0, 10), p(0, 10), p(6, 10), p(6, 0)};
  EXPECT_NEAR(AtTimeError(s[0], s[3]), 4.0, 1e-12);
  const auto clusters = ConsensusCandidates(s, 2);
  ASSERT_EQ(clusters.size(), 2u);
  EXPECT_EQ(clusters[0], p(2, 10));
  EXPECT_EQ(clusters[1], p(6, 0));
  const auto risk = RiskCandidates(s, 2);
  ASSERT_EQ(risk.size(), 2u);
  EXPECT_EQ(risk[0], p(2, 10));
  EXPECT_EQ(risk[1], p(6, 10));
  // distances and charges are taken between to_xy(pairs). Dropping the b half makes ADE = |da| / 2
  // and s3, s4 both 6: {median, p(6,0)} now serves s3 at 0 (s4 may not match its own cluster
  // and pays 4): 0 + 2 + 2 + 0 + 4 = 8, 1.6; s3's entry (s3 pays 4, s4 0) and s4's (s4 pays 4,
  // s3 0) tie at 1.6, s1 / s2 give 2.0, s0 2.4; the tie goes to the lowest entry, the cluster.
  auto front = [](const Pairs& t) {
    Pairs f = t;
    for (int i = 6; i < 12; ++i) f[2 * i] = 0;
    return f;
  };
  const auto front_risk = RiskCandidates(s, 2, front);
  ASSERT_EQ(front_risk.size(), 2u);
  EXPECT_EQ(front_risk[1], p(6, 0));
  // (Refined, {p(2, 10), p(6, 10)} stays: s3 and s4 pick p(6, 10), and their first 3 s agree.)
  // a lone wild sample serves nothing but itself. Offsets 0, 1, 2, 3, 20 (ADE = charge = the
  // offset difference): the median 2, the clusters' second candidate the 20 alone. Were a sample
  // allowed to match itself, {2, 20} would charge 2 + 1 + 0 + 1 + 0 = 4 and win. Barred, the 20
  // pays at least 17 whatever is chosen; with 1 as the second candidate the samples pay 1 (to
  // it), 1 (to the median, itself barred), 0, 1, 18: 21; with 3, 2 + 1 + 0 + 1 + 17 = 21 too;
  // with any other entry, 22: 1 wins the tie, placed before 3 in the pool. Refined: samples 0
  // and 1 pick it, so its first 3 s move to their geometric median, offset 0.5 (any point between
  // two is one; the iteration starts at their midpoint and stays).
  auto shifted = [](double x) {
    Pairs t{};
    for (int i = 0; i < 12; ++i) t[2 * i] = x + i;
    return t;
  };
  const std::vector<Pairs> wild = {shifted(0), shifted(1), shifted(2), shifted(3), shifted(20)};
  EXPECT_EQ(ConsensusCandidates(wild, 2)[1], shifted(20));
  const auto barred = RiskCandidates(wild, 2);
  ASSERT_EQ(barred.size(), 2u);
  EXPECT_EQ(barred[0], shifted(2));
  for (int i = 0; i < 12; ++i) {
    EXPECT_NEAR(barred[1][2 * i], (i < kRefinedWaypoints ? 0.5 : 1.0) + i, 1e-9) << i;
    EXPECT_EQ(barred[1][2 * i + 1], 0.0);
  }
  EXPECT_EQ(RiskCandidates(s, 1).size(), 1u);
  EXPECT_TRUE(RiskCandidates({}, 6).empty());
  EXPECT_EQ(*ParseSelection("risk"), Selection::kRisk);
  EXPECT_EQ(*ParseSelection("clusters"), Selection::kClusters);
  EXPECT_FALSE(ParseSelection("kmeans").ok());
}

TEST(Consensus, GeometricMedianByHand) {
  // An equilateral triangle: the Fermat point, its centre (1, sqrt(3) / 3); the iteration starts
  // at the coordinate-wise median (1, 0) and has to walk there.
  const auto c = GeometricMedian({{0, 0}, {2, 0}, {1, std::sqrt(3.0)}});
  EXPECT_NEAR(c[0], 1.0, 1e-6);
  EXPECT_NEAR(c[1], std::sqrt(3.0) / 3, 1e-6);
  // Collinear points: the middle one, whatever the outlier's distance (a mean would follow it).
  const auto m = GeometricMedian({{0, 0}, {0, 1}, {0, 50}});
  EXPECT_NEAR(m[0], 0.0, 1e-6);
  EXPECT_NEAR(m[1], 1.0, 1e-6);
  EXPECT_EQ(GeometricMedian({}), (std::array<double, 2>{0, 0}));
}

TEST(Consensus, RefineNearTermByHand) {
  // Candidates along x = 0 (candidate 0), 10 and 20 at every waypoint. Samples: three at x = 10
  // whose first 3 s sit at y = 0, 1 and 5 (they pick candidate 1: ADE <= 2.5 against 10 to the
  // others), one at x = 20 with y = 3 there (alone at candidate 2), one at x = 0.5 (candidate 0).
  auto line = [](double x, double near_y) {
    Pairs t{};
    for (int i = 0; i < 12; ++i) t[2 * i] = x, t[2 * i + 1] = i < kRefinedWaypoints ? near_y : 0;
    return t;
  };
  std::vector<Pairs> cands = {line(0, 0), line(10, 0), line(20, 0)};
  const std::vector<Pairs> samples = {line(10, 0), line(10, 1), line(10, 5), line(20, 3), line(0.5, 0)};
  RefineNearTerm(samples, &cands);
  EXPECT_EQ(cands[0], line(0, 0));   // the median is never moved
  EXPECT_EQ(cands[2], line(20, 0));  // one sample is no estimate of anything
  for (int i = 0; i < 12; ++i) {     // the middle of 0, 1, 5 for the first 3 s, the rest kept
    EXPECT_NEAR(cands[1][2 * i], 10.0, 1e-6) << i;
    EXPECT_NEAR(cands[1][2 * i + 1], i < kRefinedWaypoints ? 1.0 : 0.0, 1e-6) << i;
  }
}

}  // namespace
}  // namespace navidrive::driver
