// The step bound (grammar.h StepBound) in the pick (token_pick.h), the consensus candidates
// (candidates.h) and the truth check of train, on hand-made logits, samples and clips; expected
// values worked out by hand in the comments.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "action/kinematics.h"
#include "driver/driver.h"
#include "driver/data/grammar.h"
#include "driver/sample/candidates.h"
#include "driver/model/model_dir.h"
#include "driver/sample/token_pick.h"
#include "driver/data/tokenizer.h"
#include "util/hash.h"

namespace navidrive::driver {
namespace {

// Bytes + the 200 fixed number pieces ("10".."99", ".0".."9", ".00"..".99"), no learned merge.
const Tokenizer& Pieces() {
  static const Tokenizer tok =
      Tokenizer::Train({"(1.00, 2.00)"}, 260 + Tokenizer::kNumberPieces, NumberTokens::kPieces).value();
  return tok;
}

int Id(const std::string& piece) {
  const std::vector<int> ids = Pieces().Encode(piece);
  EXPECT_EQ(ids.size(), 1u) << piece;
  return ids[0];
}

// Logits that prefer the same pieces at every step, whatever was written: "90" most, then the
// ones below; everything else 0.
std::vector<float> Preferring(const std::vector<std::pair<std::string, float>>& prefs) {
  std::vector<float> l(static_cast<size_t>(Pieces().vocab_size()), 0.0f);
  for (const auto& [piece, logit] : prefs) l[static_cast<size_t>(Id(piece))] = logit;
  return l;
}

// One row decoded under the grammar (and the bound, when given) with the same logits every step.
std::string DecodeRow1(const std::vector<float>& logits, Target target, const StepBound* bound, double speed_mps,
                       bool greedy, uint64_t seed, int* redraws) {
  OutputGrammar grammar(2, target == Target::kActions ? 3 : 2);
  const Tokenizer& tok = Pieces();
  DecodeRow row;
  row.greedy = greedy;
  row.rng.Seed(seed);
  if (bound != nullptr) row.bound = bound->Start(speed_mps);
  const PickOptions pick{1.0, 1.0, false};
  for (int step = 0; step <= grammar.MaxBytes(); ++step) {
    double lp = 0;
    const int t = PickToken(logits.data(), tok.vocab_size(), &grammar.AllowedIds(row.state, tok), &row, pick, &lp,
                            PickBound{bound, &tok});
    if (t == Tokenizer::kEos) break;
    row.ids.push_back(t);
    row.state = grammar.TokenTransitions(row.state, tok)[t];
  }
  if (redraws != nullptr) *redraws = row.bound_redraws;
  return tok.Decode(row.ids);
}

std::string Repeat(const std::string& first, const std::string& rest) {
  std::string s = first;
  for (int i = 1; i < kNumFuture; ++i) s += ", " + rest;
  return s;
}

TEST(StepBound, GreedyWaypointsStayWithinTheBoundWhereTheLogitsWantMore) {
  const auto logits = Preferring({{"90", 10}, {"24", 9}, {".99", 8}, {".71", 7}, {".70", 6}, {"0", 4}});
  // Unbounded: "90" ".99" for every number (the first step is 128.7 m).
  EXPECT_EQ(DecodeRow1(logits, Target::kWaypoints, nullptr, 0, true, 0, nullptr),
            Repeat("(90.99, 90.99)", "(90.99, 90.99)"));
  // B = 25 from the origin: "90" (90.00..909.99) crosses, "24" then ".99": x = 24.99. y within
  // sqrt(25^2 - 24.99^2) = 0.707: "90", "24" and then "0" ".99", ".71" cross, "0" ".70" does not:
  // (24.99, 0.70), 24.9998 m. Then x within [-0.01, 49.99]: 24.99 again; dx = 0, so y within
  // 0.70 +- 25: 24.99. From there on (24.99, 24.99). Redraws: 3 in the first waypoint (x's integer,
  // y's integer and decimals), then 2 in each of the 11 others (x's and y's "90"): 25.
  const StepBound bound(25, Target::kWaypoints);
  int redraws = 0;
  EXPECT_EQ(DecodeRow1(logits, Target::kWaypoints, &bound, 0, true, 0, &redraws),
            Repeat("(24.99, 0.70)", "(24.99, 24.99)"));
  EXPECT_EQ(redraws, 25);
}

TEST(StepBound, SampledWaypointsStayWithinTheBound) {
  const auto logits = Preferring({{"90", 12}, {"-", 2}, {"30", 3}, {"9", 1}});
  const StepBound bound(25, Target::kWaypoints);
  int hit_rows = 0;
  for (uint64_t seed = 0; seed < 40; ++seed) {
    int redraws = 0;
    const auto pairs = ParsePairs(DecodeRow1(logits, Target::kWaypoints, &bound, 0, false, seed, &redraws));
    ASSERT_TRUE(pairs.has_value()) << seed;
    EXPECT_LE(LargestStepM(pairs->data(), 2), 25.0 + 1e-9) << seed;
    hit_rows += redraws > 0;
    // without the bound these logits take x = 90.xx (or 900+) at once
    const auto free = ParsePairs(DecodeRow1(logits, Target::kWaypoints, nullptr, 0, false, seed, nullptr));
    ASSERT_TRUE(free.has_value());
    EXPECT_GT(LargestStepM(free->data(), 2), 25.0) << seed;
  }
  EXPECT_EQ(hit_rows, 40);
}

TEST(StepBound, AWideBoundDrawsWhatTheUnboundedDecodeDraws) {
  const auto logits = Preferring({{"10", 3}, {"-", 1}, {"2", 2}, {".5", 2}, {".50", 1.5}});
  const StepBound wide(1e4, Target::kWaypoints), actions_wide(1e4, Target::kActions);
  for (uint64_t seed = 0; seed < 30; ++seed) {
    int redraws = -1;
    EXPECT_EQ(DecodeRow1(logits, Target::kWaypoints, &wide, 0, false, seed, &redraws),
              DecodeRow1(logits, Target::kWaypoints, nullptr, 0, false, seed, nullptr));
    EXPECT_EQ(redraws, 0);
    EXPECT_EQ(DecodeRow1(logits, Target::kActions, &actions_wide, 8, false, seed, &redraws),
              DecodeRow1(logits, Target::kActions, nullptr, 8, false, seed, nullptr));
    EXPECT_EQ(redraws, 0);
  }
}

TEST(StepBound, ActionsAreHeldToTheSpeedsTheBoundAllows) {
  // a and kappa both take "90" ".00" "0" where they can. From 10 m/s with B = 25 (2 B / dt = 100
  // m/s): step 0 allows |v'| <= 90, a in [-200, 160]: a = 90, v' = 55 (16.25 m). Step 1 allows
  // |v'| <= 45, a in [-200, -20]: "90" and "0" cross, "-" "90": a = -90, v' = 10. So on: 90, -90, ...
  // with a redraw at each odd step (6). Unbounded, a = 90 throughout and v reaches 550 m/s.
  const auto logits = Preferring({{"90", 10}, {".00", 5}, {"0", 4}, {"-", 3}, {"20", 2}});
  const StepBound bound(25, Target::kActions);
  int redraws = 0;
  const std::string text = DecodeRow1(logits, Target::kActions, &bound, 10, true, 0, &redraws);
  std::string want;
  for (int i = 0; i < kNumFuture; ++i) want += std::string(i ? ", " : "") + (i % 2 ? "(-90.00, 90.000)" : "(90.00, 90.000)");
  EXPECT_EQ(text, want);
  EXPECT_EQ(redraws, 6);
  const auto actions = ParsePairs(text, 2, 3);
  ASSERT_TRUE(actions.has_value());
  // the displacement of each integrated step (action/kinematics.h, not the bound's arithmetic)
  EXPECT_LE(LargestStepM(ActionsToWaypoints(*actions, 10).data(), 2), 25.0 + 1e-9);
  const auto free = ParsePairs(DecodeRow1(logits, Target::kActions, nullptr, 10, true, 0, nullptr), 2, 3);
  ASSERT_TRUE(free.has_value());
  double speed = 10;
  for (int i = 0; i < kNumFuture; ++i) speed += (*free)[2 * i] * action::kDtS;
  EXPECT_DOUBLE_EQ(speed, 550.0);
  // a clip faster than 2 B / dt cannot keep its first step within B
  EXPECT_TRUE(bound.Reachable(100));
  EXPECT_FALSE(bound.Reachable(100.5));
  EXPECT_TRUE(StepBound(25, Target::kWaypoints).Reachable(1e3));
}

TEST(StepBound, FeedSaysWhetherAPrefixCanStillEndWithinTheBound) {
  const StepBound bound(25, Target::kWaypoints);
  const auto feed = [&](const std::string& bytes) {
    StepBound::Row r = bound.Start(0);
    return bound.Feed(bytes, &r);
  };
  EXPECT_TRUE(feed("(2"));         // 2.xx, 20.xx
  EXPECT_TRUE(feed("(-25.00"));    // exactly B
  EXPECT_FALSE(feed("(-25.01"));   // 1 cm beyond
  EXPECT_TRUE(feed("(-"));
  EXPECT_FALSE(feed("(26"));       // 26.xx, 26x.xx
  EXPECT_TRUE(feed("(0.5"));
  EXPECT_TRUE(feed("(15.00, -20.00)"));   // 25.00 m
  EXPECT_FALSE(feed("(15.00, -20.01)"));
  EXPECT_TRUE(feed("(15.00, -2"));  // -2.xx
  EXPECT_TRUE(feed("(20.00, 15.00), (40.00, 30.00)"));  // 25 m, then 25 m
  EXPECT_FALSE(feed("(20.00, 15.00), (40.01, 30.00)"));
}

TEST(StepBound, ClampBringsAMedianWithinTheBound) {
  // Three samples, each within B = 25 at every step; their coordinate-wise median is not:
  //   A: (0, 0) then (25, 0); B: (0, 0) then (0, 25); C: (17, 17) then (25, 25)  (24.04 m, 11.3 m)
  // median of waypoint 0: (0, 0); of waypoints 1..11: (25, 25), a 35.36 m step. Clamped: onto
  // the 25 m circle, 25 / sqrt(2) = 17.677 each, rounded toward (0, 0): (17.67, 17.67); waypoint
  // 2 is then 10.37 m on, within.
  const auto sample = [](double x0, double y0, double x1, double y1) {
    Pairs p{};
    p[0] = x0, p[1] = y0;
    for (int i = 1; i < kNumFuture; ++i) p[2 * i] = x1, p[2 * i + 1] = y1;
    return p;
  };
  const std::vector<Pairs> samples = {sample(0, 0, 25, 0), sample(0, 0, 0, 25), sample(17, 17, 25, 25)};
  for (const Pairs& s : samples) ASSERT_LE(LargestStepM(s.data(), 2), 25.0);
  const std::vector<Pairs> median = SelectCandidates(samples, 1, Selection::kClusters, Target::kWaypoints, 0);
  ASSERT_EQ(median.size(), 1u);
  EXPECT_NEAR(LargestStepM(median[0].data(), 2), 25 * std::sqrt(2.0), 1e-9);
  const std::vector<Pairs> bounded = SelectCandidates(samples, 1, Selection::kClusters, Target::kWaypoints, 0, 25);
  ASSERT_EQ(bounded.size(), 1u);
  EXPECT_DOUBLE_EQ(bounded[0][0], 0.0);
  EXPECT_DOUBLE_EQ(bounded[0][2], 17.67);
  EXPECT_DOUBLE_EQ(bounded[0][3], 17.67);
  EXPECT_DOUBLE_EQ(bounded[0][4], 25.0);
  EXPECT_DOUBLE_EQ(bounded[0][5], 25.0);
  EXPECT_LE(LargestStepM(bounded[0].data(), 2), 25.0);
  // within the bound, a candidate is only rounded to the text's decimals
  EXPECT_EQ(StepBound(25, Target::kWaypoints).Clamp(samples[2], 0), samples[2]);
  // actions: a = 200 from 10 m/s would reach 110 m/s; the bound allows v' <= 90: a = 160
  Pairs fast{};
  fast[0] = 200;
  const Pairs clamped = StepBound(25, Target::kActions).Clamp(fast, 10);
  EXPECT_DOUBLE_EQ(clamped[0], 160.0);
  EXPECT_LE(LargestStepM(ActionsToWaypoints(clamped, 10).data(), 2), 25.0 + 1e-9);
}

// 100 clips, `over` of them at 60 m/s (30 m steps), the others at 10 m/s (5 m).
std::vector<Example> Clips(int over) {
  std::vector<Example> ex(100);
  for (int c = 0; c < 100; ++c) {
    ex[c].token = "clip-" + std::to_string(c);
    const double speed = c < over ? 60.0 : 10.0;
    for (int i = 0; i < kNumFuture; ++i) ex[c].wp_future[3 * i] = speed * 0.5 * (i + 1);
  }
  return ex;
}

TEST(StepBound, TruthCheckCountsTheClipsThatStepFurther) {
  const TruthSteps three = CountTruthSteps(Clips(3), 25);
  EXPECT_EQ(three.clips, 100);
  EXPECT_EQ(three.over, 3);
  EXPECT_DOUBLE_EQ(three.largest_m, 30.0);
  EXPECT_EQ(three.largest_token, "clip-0");
  const std::string w = TruthStepsWarning(three, 25);
  EXPECT_NE(w.find("3 of 100 training clips (3.0 %)"), std::string::npos) << w;
  EXPECT_NE(w.find("--max-step-m 25 m"), std::string::npos) << w;
  EXPECT_NE(w.find("30.00 m, clip clip-0"), std::string::npos) << w;
  // 1 % is not more than 1 %; 2 % is
  EXPECT_EQ(TruthStepsWarning(CountTruthSteps(Clips(1), 25), 25), "");
  EXPECT_NE(TruthStepsWarning(CountTruthSteps(Clips(2), 25), 25), "");
  EXPECT_EQ(TruthStepsWarning(CountTruthSteps(Clips(3), 30), 30), "");  // a 30 m step is not above 30 m
}

TEST(StepBound, BadBoundsAreUsageErrors) {
  for (double bad : {0.0, -1.0, std::nan(""), static_cast<double>(INFINITY)}) {
    PredictOptions p;
    p.model_dir = "m", p.shards.clips = "c", p.out_path = "o";
    p.max_step_m = bad;
    const Status ps = p.Check();
    EXPECT_EQ(ps.code(), StatusCode::kInvalidArgument) << bad;
    EXPECT_NE(ps.message().find("--max-step-m must be a finite number of meters > 0"), std::string::npos) << ps.ToString();
    TrainOptions t;
    t.train.clips = "c", t.train.commands = "k", t.train.reasons = "r", t.out_dir = "o";
    t.model = PresetConfig(Preset::kTiny);
    t.model.max_step_m = bad;
    const Status ts = t.Check();
    EXPECT_EQ(ts.code(), StatusCode::kInvalidArgument) << bad;
    EXPECT_NE(ts.message().find("--max-step-m"), std::string::npos) << ts.ToString();
  }
  PredictOptions p;
  p.model_dir = "m", p.shards.clips = "c", p.out_path = "o";
  p.max_step_m = 25;
  EXPECT_TRUE(p.Check().ok());
  p.constrained = false;
  EXPECT_EQ(p.Check().code(), StatusCode::kInvalidArgument);
}

TEST(StepBound, ConfigKeepsTheBoundOutOfTheWeightsFingerprint) {
  ModelConfig m = PresetConfig(Preset::kTiny);  // an LM, bound 25 m
  PromptOptions p;
  const std::string with = ConfigJson(m, p, "abc");
  EXPECT_NE(with.find("  },\n  \"decode\": {\n    \"max_step_m\": 25\n  },\n  \"tokenizer_hash\": \"abc\"\n}\n"),
            std::string::npos)
      << with;
  ModelConfig back;
  PromptOptions pback;
  std::string hash;
  ASSERT_TRUE(ParseConfigJson("config.json", with, &back, &pback, &hash).ok());
  EXPECT_EQ(back.max_step_m, 25.0);
  EXPECT_EQ(ConfigJson(back, pback, hash), with);
  // the same model without the bound: the config of a model trained before it
  m.max_step_m = 0;
  const std::string without = ConfigJson(m, p, "abc");
  EXPECT_EQ(without.find("decode"), std::string::npos);
  ASSERT_TRUE(ParseConfigJson("old.json", without, &back, &pback, &hash).ok());
  EXPECT_EQ(back.max_step_m, 0.0);
  EXPECT_EQ(Fingerprint(with), HashBytes(without));
  EXPECT_EQ(Fingerprint(without), HashBytes(without));
  m.max_step_m = 12.5;
  EXPECT_NE(ConfigJson(m, p, "abc").find("\"max_step_m\": 12.5\n"), std::string::npos);
  EXPECT_EQ(Fingerprint(ConfigJson(m, p, "abc")), HashBytes(without));
  // a bound config.json cannot hold
  const std::string negative = std::string(with).replace(with.find("25\n"), 2, "-1");
  const Status bad = ParseConfigJson("edited.json", negative, &back, &pback, &hash);
  EXPECT_EQ(bad.code(), StatusCode::kInvalidData);
  EXPECT_NE(bad.message().find("edited.json: max_step_m must be"), std::string::npos) << bad.ToString();
}

}  // namespace
}  // namespace navidrive::driver
