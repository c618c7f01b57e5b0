// util/rng.h against numbers from outside it: splitmix64's published first outputs for state 0,
// and a second implementation (a few lines of Python with arbitrary-precision integers) for the
// bounded draws and the shuffle.
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <vector>

#include "util/rng.h"

namespace navidrive {
namespace {

TEST(Rng, SplitMix64FromStateZero) {
  Rng rng(0);
  EXPECT_EQ(rng.Next(), 0xE220A8397B1DCDAFull);
  EXPECT_EQ(rng.Next(), 0x6E789E6AA1B965F4ull);
  EXPECT_EQ(rng.Next(), 0x06C45D188009454Full);
  EXPECT_EQ(Rng::Mix(0), 0u);
}

TEST(Rng, DrawsMatchASecondImplementation) {
  Rng u(0);
  EXPECT_DOUBLE_EQ(u.Uniform01(), 0.8833108082136426);  // (0xE220A8397B1DCDAF >> 11) / 2^53
  Rng below(7);
  std::vector<uint64_t> got;
  for (int i = 0; i < 10; ++i) got.push_back(below.Below(10));
  EXPECT_EQ(got, (std::vector<uint64_t>{3, 0, 9, 5, 4, 2, 4, 3, 1, 4}));
  Rng shuffle(42);
  std::vector<int> v(8);
  std::iota(v.begin(), v.end(), 0);
  shuffle.Shuffle(std::span<int>(v));
  EXPECT_EQ(v, (std::vector<int>{4, 3, 2, 0, 7, 6, 1, 5}));
}

TEST(Rng, DrawsStayInRange) {
  Rng rng(Rng::Mix(11));
  for (int i = 0; i < 10000; ++i) {
    const double x = rng.Uniform(-2.5, 4.0);
    ASSERT_GE(x, -2.5);
    ASSERT_LT(x, 4.0);
    const int k = rng.Int(3, 5);
    ASSERT_GE(k, 3);
    ASSERT_LE(k, 5);
    ASSERT_LT(rng.Below(3), 3u);
  }
  std::vector<int> one = {9};
  rng.Shuffle(std::span<int>(one));  // nothing to swap
  EXPECT_EQ(one, std::vector<int>{9});
}

}  // namespace
}  // namespace navidrive
