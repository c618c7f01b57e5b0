// util/json.h: the spaced layout written out by hand, and what any string becomes read back by
// nlohmann's parser.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "util/json.h"

namespace navidrive {
namespace {

TEST(Json, SpacedLayoutAsPythonWritesIt) {
  const Json v = {{"version", "v1.0-mini"}, {"scenes", {"a", "b"}}, {"radius_m", 30.0}, {"gap_s", 0.5},
                  {"tiny", 1e-05}, {"agents", true}, {"n", 4}, {"none", nullptr}, {"empty", Json::array()}};
  EXPECT_EQ(DumpSpaced(v),
            R"({"version": "v1.0-mini", "scenes": ["a", "b"], "radius_m": 30, "gap_s": 0.5, "tiny": 1e-05, )"
            R"("agents": true, "n": 4, "none": null, "empty": []})");
  EXPECT_EQ(DumpCompact(v["scenes"]), R"(["a","b"])");
}

TEST(Json, AnyStringReadsBack) {
  const std::string odd = "quote \" backslash \\ newline \n tab \t bell \x07 \xc3\xa9";
  const Json v = {{odd, odd}};
  const Json back = Json::parse(DumpSpaced(v));
  EXPECT_EQ(back[odd], odd);
  EXPECT_EQ(Json::parse(DumpCompact(v))[odd], odd);
}

TEST(Json, WhatJsonCannotHoldIsNullOrReplaced) {
  const Json v = {{"nan", std::nan("")}, {"inf", std::numeric_limits<double>::infinity()}};
  EXPECT_EQ(DumpSpaced(v), R"({"nan": null, "inf": null})");
  const Json bad = std::string("ok \xff end");  // not UTF-8
  EXPECT_EQ(Json::parse(DumpSpaced(bad)).get<std::string>(), "ok \xef\xbf\xbd end");
}

// The streaming escaper writes what nlohmann writes, for every ASCII byte and for UTF-8 text.
TEST(Json, AppendJsonStringEscapesAsNlohmannDoes) {
  for (int c = 0; c < 128; ++c) {
    const std::string s = "a" + std::string(1, static_cast<char>(c)) + "b";
    std::string ours;
    AppendJsonString(s, &ours);
    EXPECT_EQ(ours, Json(s).dump()) << "byte " << c;
    EXPECT_EQ(Json::parse(ours).get<std::string>(), s) << "byte " << c;
  }
  const std::string text = "Perception: a \"bus\" ahead\n\nAction: slow down \xe2\x80\x94 then stop";
  std::string ours;
  AppendJsonString(text, &ours);
  EXPECT_EQ(ours, Json(text).dump());
}

}  // namespace
}  // namespace navidrive
