// The output grammar and target formats (grammar.h, dataset.h).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "driver/data/dataset.h"
#include "driver/data/grammar.h"

namespace navidrive::driver {
namespace {

TEST(Grammar, AcceptsTheTargetFormatOnly) {
  const std::string good =
      "(1.00, 0.00), (2.00, 0.10), (3.00, -0.20), (4.00, 0.30), (5.00, 0.40), (6.00, 0.50), (7.00, 0.60), "
      "(8.00, 0.70), (9.00, 0.80), (10.00, 0.90), (11.00, 1.00), (123.45, -1.10)";
  auto p = ParsePairs(good);
  ASSERT_TRUE(p.has_value());
  EXPECT_DOUBLE_EQ((*p)[0], 1.0);
  EXPECT_DOUBLE_EQ((*p)[5], -0.2);
  EXPECT_DOUBLE_EQ((*p)[22], 123.45);
  EXPECT_DOUBLE_EQ((*p)[23], -1.1);
  EXPECT_FALSE(ParsePairs(good.substr(0, good.size() - 16)).has_value());  // 11 pairs
  EXPECT_FALSE(ParsePairs(good + ", (1.00, 2.00)").has_value());           // 13 pairs
  EXPECT_FALSE(ParsePairs("(1.0, 0.00)" + good.substr(12)).has_value());    // one decimal
  EXPECT_FALSE(ParsePairs("(1234.00, 0.00)" + good.substr(12)).has_value());
  EXPECT_FALSE(ParsePairs("(01.00, 0.00)" + good.substr(12)).has_value());   // leading zero
  EXPECT_FALSE(ParsePairs("(1.00, -00.00)" + good.substr(12)).has_value());
  EXPECT_TRUE(ParsePairs("(100.00, -0.05)" + good.substr(12)).has_value());
  // actions: kappa with 3 decimals
  std::string act;
  for (int i = 0; i < 12; ++i) act += std::string(i ? ", " : "") + "(0.50, -0.012)";
  EXPECT_TRUE(ParsePairs(act, 2, 3).has_value());
  EXPECT_FALSE(ParsePairs(act, 2, 2).has_value());
  double wp[36] = {};
  for (int i = 0; i < 12; ++i) wp[3 * i] = 1.005 * (i + 1), wp[3 * i + 1] = -0.0001;
  const std::string formatted = FormatWaypointTarget(wp);
  EXPECT_EQ(formatted.substr(0, 14), "(1.00, 0.00), ");  // 1.005 prints as 1.00 (binary 1.00499..), -0.00 as 0.00
  EXPECT_TRUE(ParsePairs(formatted).has_value());
}

}  // namespace
}  // namespace navidrive::driver
