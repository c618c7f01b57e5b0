// The byte-level BPE (tokenizer.h): determinism, round trips, the two number spellings.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "driver/data/tokenizer.h"

namespace navidrive::driver {
namespace {

TEST(Tokenizer, DeterministicRoundTripAndDigitsStaySingle) {
  const std::vector<std::string> corpus = {"the road ahead is clear, the car keeps its lane",
                                           "(12.34, -0.56), (13.00, 0.25)", "the the the road road"};
  auto a = Tokenizer::Train(corpus, 300, NumberTokens::kDigits).value();
  auto b = Tokenizer::Train(corpus, 300, NumberTokens::kDigits).value();
  EXPECT_EQ(a.ToJson(), b.ToJson());
  EXPECT_GT(a.vocab_size(), 260);
  const std::string text = "the road (12.34, -0.56) ahead\nünïcode";
  EXPECT_EQ(a.Decode(a.Encode(text)), text);
  // "12.34" is 5 tokens: every digit and the point alone.
  EXPECT_EQ(a.Encode("12.34").size(), 5u);
  auto c = Tokenizer::FromJson(a.ToJson()).value();
  EXPECT_EQ(c.Encode(text), a.Encode(text));
  EXPECT_FALSE(Tokenizer::FromJson("{\"type\": \"other\"}").ok());
  EXPECT_FALSE(Tokenizer::FromJson(R"({"type":"navidrive-byte-bpe","merges":[[999,5]],"vocab_size":261})").ok());
  // a tokenizer saved before the "numbers" key existed reads as digits
  auto old = Tokenizer::FromJson(R"({"type":"navidrive-byte-bpe","merges":[],"vocab_size":260})");
  ASSERT_TRUE(old.ok());
  EXPECT_EQ(old->numbers(), NumberTokens::kDigits);
  EXPECT_EQ(old->Encode("12.34").size(), 5u);
}

TEST(Tokenizer, NumberPiecesSpellWholeMetersThenCentimeters) {
  const std::vector<std::string> corpus = {"the road ahead is clear, the car keeps its lane",
                                           "(12.34, -0.56), (13.00, 0.25)", "speed 4.20 m/s.\n"};
  EXPECT_FALSE(Tokenizer::Train(corpus, 400, NumberTokens::kPieces).ok());  // below 260 + 200
  auto a = Tokenizer::Train(corpus, 520, NumberTokens::kPieces).value();
  EXPECT_EQ(a.ToJson(), Tokenizer::Train(corpus, 520, NumberTokens::kPieces).value().ToJson());
  EXPECT_EQ(a.numbers(), NumberTokens::kPieces);
  auto pieces = [&](std::string_view text) {
    std::vector<std::string> out;
    for (int id : a.Encode(text)) out.push_back(a.Piece(id));
    return out;
  };
  // every value written with 2 decimals below 100 m is an integer piece and a fraction piece,
  // including ones the corpus never had
  for (int cm = 0; cm < 10000; cm += 7) {
    const std::string v = fmt::format("{}.{:02d}", cm / 100, cm % 100);
    const auto p = pieces(v);
    ASSERT_EQ(p.size(), 2u) << v;
    EXPECT_EQ(p[0], std::to_string(cm / 100));
    EXPECT_EQ(p[1], fmt::format(".{:02d}", cm % 100));
  }
  std::vector<std::string> numeric;
  for (const std::string& p : pieces("(12.34, -0.56)")) {
    if (p.find_first_of("0123456789") != std::string::npos) numeric.push_back(p);
  }
  EXPECT_EQ(numeric, (std::vector<std::string>{"12", ".34", "0", ".56"}));
  // a sentence's full stop is not a fraction; 3-digit integers and 3-decimal fractions still round-trip
  const std::string text = "speed 4.20 m/s.\n(123.45, -0.012) ahead.";
  EXPECT_EQ(a.Decode(a.Encode(text)), text);
  EXPECT_EQ(pieces("4.20."), (std::vector<std::string>{"4", ".20", "."}));
  auto b = Tokenizer::FromJson(a.ToJson());
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  EXPECT_EQ(b->Encode(text), a.Encode(text));
  // a pieces tokenizer whose fixed merges were altered is refused
  nlohmann::json bad = nlohmann::json::parse(a.ToJson());
  std::swap(bad["merges"][0], bad["merges"][1]);  // ".1" made before ".0": still valid ids
  EXPECT_FALSE(Tokenizer::FromJson(bad.dump()).ok());
}

}  // namespace
}  // namespace navidrive::driver
