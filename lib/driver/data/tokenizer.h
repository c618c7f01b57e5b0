// Byte-level BPE, trained on the corpus and saved with the model (tokenizer.json).
//
// Pre-tokenization: text splits into chunks — a run of letters (with at most one leading space),
// a number part, or a run of other bytes (spaces, punctuation, newlines). Merges never cross a
// chunk. How numbers are spelled is the tokenizer's NumberTokens mode, saved with it:
//   digits: every digit is its own chunk and never merged: "12.34" is 1 2 . 3 4 (5 tokens).
//   pieces: a run of digits is one chunk and so is a point with the digits after it, and the
//     integers 10..99 and the fractions .0 .. .99 are merges made before any learned one, so
//     "12.34" is 12 .34 (2 tokens): the integer part is one choice over whole meters, the
//     fraction one over centimeters. The first token of a number then fixes its magnitude (with
//     digits, "1" begins 1.50 and 10.20 alike), and a waypoint list is 2.5x shorter.
// Training is deterministic: the most frequent pair wins, ties broken by the smaller (left id,
// right id).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "util/status.h"

namespace navidrive::driver {

enum class NumberTokens { kDigits, kPieces };
Result<NumberTokens> ParseNumberTokens(std::string_view name);  // "digits" | "pieces"
const char* NumberTokensName(NumberTokens mode);

class Tokenizer {
 public:
  static constexpr int kPad = 0;
  static constexpr int kBos = 1;
  static constexpr int kEos = 2;
  static constexpr int kSep = 3;  // starts the assistant turn
  static constexpr int kNumSpecial = 4;
  static constexpr int kByteBase = kNumSpecial;  // ids 4..259 are the 256 bytes

  // Learns up to vocab_size - 260 merges (fewer when no pair occurs twice); in pieces mode the
  // first kNumberPieces of them are the fixed number merges.
  static constexpr int kNumberPieces = 90 + 10 + 100;
  static Result<Tokenizer> Train(const std::vector<std::string>& corpus, int vocab_size, NumberTokens numbers);
  static Result<Tokenizer> FromJson(std::string_view json);
  static Result<Tokenizer> Load(const std::string& path);
  std::string ToJson() const;
  Status Save(const std::string& path) const;

  int vocab_size() const { return static_cast<int>(pieces_.size()); }
  std::vector<int> Encode(std::string_view text) const;
  std::string Decode(const std::vector<int>& ids) const;  // specials are dropped
  // Bytes of a token ("" for specials).
  const std::string& Piece(int id) const { return pieces_[id]; }
  NumberTokens numbers() const { return numbers_; }

 private:
  std::vector<std::string_view> Chunks(std::string_view text) const;
  void Build();
  std::vector<int> EncodeChunk(std::string_view chunk) const;

  NumberTokens numbers_ = NumberTokens::kDigits;
  std::vector<std::pair<int, int>> merges_;
  std::vector<std::string> pieces_;
  std::unordered_map<uint64_t, int> rank_;  // (left << 32 | right) -> merge index
  mutable std::unordered_map<std::string, std::vector<int>> cache_;
};

}  // namespace navidrive::driver
