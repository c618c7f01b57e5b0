// The sampler's per-step pick (sample/token_pick.h), on logits written by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "driver/sample/token_pick.h"
#include "driver/data/tokenizer.h"

namespace navidrive::driver {
namespace {

// 8 tokens: the 4 specials, then 4 others. Pad, <s> and <assistant> are never picked however large.
std::vector<float> Logits() { return {9.0f, 9.0f, 0.5f, 9.0f, 1.0f, 3.0f, 2.0f, -1.0f}; }

double LogSoftmaxByHand(const std::vector<float>& l, int i) {
  double z = 0;
  for (float v : l) z += std::exp(static_cast<double>(v));
  return l[i] - std::log(z);
}

TEST(TokenPick, GreedyTakesTheLargestAllowedAndReportsTheRawLogProb) {
  const std::vector<float> l = Logits();
  DecodeRow row;
  row.greedy = true;
  double lp = 0;
  EXPECT_EQ(PickToken(l.data(), 8, nullptr, &row, {}, &lp), 5);
  EXPECT_NEAR(lp, LogSoftmaxByHand(l, 5), 1e-6);
  // the grammar forbids 5: the next largest allowed is 6
  std::vector<int> allowed = {4, 6, 7};
  EXPECT_EQ(PickToken(l.data(), 8, &allowed, &row, {}, &lp), 6);
  EXPECT_NEAR(lp, LogSoftmaxByHand(l, 6), 1e-6);
  // without the log-prob (predict --samples rescores instead) the pick is the same, the sum 0
  EXPECT_EQ(PickToken(l.data(), 8, &allowed, &row, {0.7, 0.8, /*logprob=*/false}, &lp), 6);
  EXPECT_EQ(lp, 0.0);
}

TEST(TokenPick, NucleusKeepsTheTopMassOnlyAndSeedsArePerRow) {
  const std::vector<float> l = Logits();
  // at temperature 1 token 5 alone holds e^3 / (e^0.5 + e + e^3 + e^2 + e^-1) = 0.62 of the allowed
  // mass: top_p 0.6 keeps it alone, so every draw picks it
  for (int seed = 0; seed < 20; ++seed) {
    DecodeRow row;
    row.rng.Seed(seed);
    double lp = 0;
    EXPECT_EQ(PickToken(l.data(), 8, nullptr, &row, {1.0, 0.6}, &lp), 5);
  }
  // top_p 1: every allowed token (2, 4..7) can come up, never a special other than </s>
  std::vector<int> seen(8, 0);
  for (int seed = 0; seed < 400; ++seed) {
    DecodeRow row;
    row.rng.Seed(seed);
    double lp = 0;
    ++seen[PickToken(l.data(), 8, nullptr, &row, {1.0, 1.0}, &lp)];
  }
  EXPECT_EQ(seen[0] + seen[1] + seen[3], 0);
  for (int i : {2, 4, 5, 6}) EXPECT_GT(seen[i], 0) << i;
  EXPECT_GT(seen[5], seen[6]);
  EXPECT_NE(SeedFor(0, "tok-a", 0), SeedFor(0, "tok-a", 1));
  EXPECT_NE(SeedFor(0, "tok-a", 0), SeedFor(0, "tok-b", 0));
  EXPECT_NE(SeedFor(0, "tok-a", 0), SeedFor(1, "tok-a", 0));
}

// At top_p 1 the draws follow the tempered softmax over the allowed tokens, computed here by
// hand: 40,000 draws, each frequency within 4 standard errors of its probability.
TEST(TokenPick, TopPOneDrawsInProportionToTheTemperedSoftmax) {
  const std::vector<float> l = Logits();
  const std::vector<int> allowed = {2, 4, 5, 6, 7};
  for (double temperature : {1.0, 0.7}) {
    std::vector<double> p(8, 0.0);
    double z = 0;
    for (int i : allowed) z += (p[i] = std::exp(l[i] / temperature));
    for (double& x : p) x /= z;
    std::vector<int> seen(8, 0);
    const int draws = 40000;
    for (int seed = 0; seed < draws; ++seed) {
      DecodeRow row;
      row.rng.Seed(seed);
      double lp = 0;
      ++seen[PickToken(l.data(), 8, &allowed, &row, {temperature, 1.0}, &lp)];
    }
    for (int i = 0; i < 8; ++i) {
      const double f = static_cast<double>(seen[i]) / draws, se = std::sqrt(p[i] * (1 - p[i]) / draws);
      EXPECT_NEAR(f, p[i], 4 * se + 1e-12) << "token " << i << " at temperature " << temperature;
    }
  }
}

}  // namespace
}  // namespace navidrive::driver
