#include "driver/data/tokenizer.h"

#include <algorithm>
#include <map>

#include <nlohmann/json.hpp>

#include "util/file.h"

namespace navidrive::driver {

namespace {

bool IsLetter(unsigned char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c >= 0x80; }
bool IsDigit(unsigned char c) { return c >= '0' && c <= '9'; }
uint64_t Key(int a, int b) { return (static_cast<uint64_t>(a) << 32) | static_cast<uint32_t>(b); }

// The fixed merges of pieces mode, in order, as ids: ". d" for each digit (ids 260..269), then
// ".d1 d2" (the 100 two-digit fractions), then "d1 d2" for d1 = 1..9 (the integers 10..99).
std::vector<std::pair<int, int>> NumberPieceMerges() {
  constexpr int kFirst = Tokenizer::kByteBase + 256;
  auto byte = [](char c) { return Tokenizer::kByteBase + static_cast<unsigned char>(c); };
  std::vector<std::pair<int, int>> m;
  for (int d = 0; d < 10; ++d) m.emplace_back(byte('.'), byte(static_cast<char>('0' + d)));
  for (int d1 = 0; d1 < 10; ++d1) {
    for (int d2 = 0; d2 < 10; ++d2) m.emplace_back(kFirst + d1, byte(static_cast<char>('0' + d2)));
  }
  for (int d1 = 1; d1 < 10; ++d1) {
    for (int d2 = 0; d2 < 10; ++d2) m.emplace_back(byte(static_cast<char>('0' + d1)), byte(static_cast<char>('0' + d2)));
  }
  return m;
}

}  // namespace

Result<NumberTokens> ParseNumberTokens(std::string_view name) {
  if (name == "digits") return NumberTokens::kDigits;
  if (name == "pieces") return NumberTokens::kPieces;
  return Status::InvalidArgument("number tokens '{}': expected digits or pieces", name);
}

const char* NumberTokensName(NumberTokens mode) { return mode == NumberTokens::kPieces ? "pieces" : "digits"; }

std::vector<std::string_view> Tokenizer::Chunks(std::string_view text) const {
  const bool pieces = numbers_ == NumberTokens::kPieces;
  // pieces mode: a point followed by a digit starts a fraction chunk
  auto fraction_at = [&](size_t k) { return pieces && text[k] == '.' && k + 1 < text.size() && IsDigit(text[k + 1]); };
  std::vector<std::string_view> out;
  size_t i = 0;
  const size_t n = text.size();
  while (i < n) {
    const unsigned char c = text[i];
    size_t j = i + 1;
    if (IsDigit(c) || fraction_at(i)) {
      // digits mode: a single digit; pieces mode: a run of digits, after the point if any
      if (pieces) {
        while (j < n && IsDigit(text[j])) ++j;
      }
    } else if (IsLetter(c) || (c == ' ' && i + 1 < n && IsLetter(text[i + 1]))) {
      while (j < n && IsLetter(text[j])) ++j;
    } else {
      // other bytes, stopping before a digit, a letter, or a space that starts a word
      while (j < n && !IsDigit(text[j]) && !IsLetter(text[j]) && !fraction_at(j) &&
             !(text[j] == ' ' && j + 1 < n && IsLetter(text[j + 1]))) {
        ++j;
      }
    }
    out.push_back(text.substr(i, j - i));
    i = j;
  }
  return out;
}

void Tokenizer::Build() {
  pieces_.assign(kByteBase, "");
  for (int b = 0; b < 256; ++b) pieces_.push_back(std::string(1, static_cast<char>(b)));
  rank_.clear();
  for (size_t m = 0; m < merges_.size(); ++m) {
    pieces_.push_back(pieces_[merges_[m].first] + pieces_[merges_[m].second]);
    rank_[Key(merges_[m].first, merges_[m].second)] = static_cast<int>(m);
  }
  cache_.clear();
}

namespace {

// The training corpus's chunks of two bytes or more as byte-id sequences, with their counts.
struct Words {
  std::vector<std::vector<int>> ids;
  std::vector<int64_t> freq;
};

// Replaces every (a, b) in the words by `id`, left to right.
void ApplyMerge(int a, int b, int id, Words* words) {
  for (auto& s : words->ids) {
    size_t out = 0;
    for (size_t k = 0; k < s.size(); ++k) {
      if (k + 1 < s.size() && s[k] == a && s[k + 1] == b) {
        s[out++] = id;
        ++k;
      } else {
        s[out++] = s[k];
      }
    }
    s.resize(out);
  }
}

// The most frequent adjacent pair (ties: the smaller (left, right)) as its key; 0 when no pair
// occurs twice.
uint64_t MostFrequentPair(const Words& words, std::unordered_map<uint64_t, int64_t>* pair_count) {
  pair_count->clear();
  for (size_t w = 0; w < words.ids.size(); ++w) {
    const auto& s = words.ids[w];
    for (size_t k = 0; k + 1 < s.size(); ++k) (*pair_count)[Key(s[k], s[k + 1])] += words.freq[w];
  }
  uint64_t best = 0;
  int64_t best_count = 1;  // a merge must occur at least twice
  for (const auto& [key, c] : *pair_count) {
    if (c > best_count || (c == best_count && best_count > 1 && key < best)) best = key, best_count = c;
  }
  return best_count < 2 ? 0 : best;
}

Words WordsOf(const std::map<std::string, int64_t>& counts) {
  Words words;
  for (const auto& [w, f] : counts) {
    std::vector<int> s;
    for (unsigned char b : w) s.push_back(Tokenizer::kByteBase + b);
    words.ids.push_back(std::move(s));
    words.freq.push_back(f);
  }
  return words;
}

}  // namespace

Result<Tokenizer> Tokenizer::Train(const std::vector<std::string>& corpus, int vocab_size, NumberTokens numbers) {
  const int fixed = numbers == NumberTokens::kPieces ? kNumberPieces : 0;
  if (vocab_size < kByteBase + 256 + fixed) {
    return Status::InvalidArgument("vocabulary size {} is below the {} specials, bytes{}", vocab_size,
                                   kByteBase + 256 + fixed, fixed > 0 ? " and number pieces" : "");
  }
  if (corpus.empty()) return Status::InvalidArgument("cannot train a tokenizer on an empty corpus");
  Tokenizer t;
  t.numbers_ = numbers;
  std::map<std::string, int64_t> counts;  // ordered: deterministic word order
  for (const std::string& text : corpus) {
    for (std::string_view c : t.Chunks(text)) {
      if (c.size() >= 2) ++counts[std::string(c)];
    }
  }
  Words words = WordsOf(counts);
  auto apply = [&](int a, int b) {
    ApplyMerge(a, b, kByteBase + 256 + static_cast<int>(t.merges_.size()), &words);
    t.merges_.emplace_back(a, b);
  };
  if (fixed > 0) {
    for (const auto& [a, b] : NumberPieceMerges()) apply(a, b);
  }
  std::unordered_map<uint64_t, int64_t> pair_count;
  for (int m = fixed; m < vocab_size - kByteBase - 256; ++m) {
    const uint64_t best = MostFrequentPair(words, &pair_count);
    if (best == 0) break;
    apply(static_cast<int>(best >> 32), static_cast<int>(best & 0xffffffffu));
  }
  t.Build();
  return t;
}

std::vector<int> Tokenizer::EncodeChunk(std::string_view chunk) const {
  std::vector<int> s;
  for (unsigned char b : chunk) s.push_back(kByteBase + b);
  while (s.size() >= 2) {
    int best_rank = -1;
    size_t best_pos = 0;
    for (size_t k = 0; k + 1 < s.size(); ++k) {
      auto it = rank_.find(Key(s[k], s[k + 1]));
      if (it != rank_.end() && (best_rank < 0 || it->second < best_rank)) best_rank = it->second, best_pos = k;
    }
    if (best_rank < 0) break;
    s[best_pos] = kByteBase + 256 + best_rank;
    s.erase(s.begin() + static_cast<std::ptrdiff_t>(best_pos) + 1);
  }
  return s;
}

std::vector<int> Tokenizer::Encode(std::string_view text) const {
  std::vector<int> ids;
  for (std::string_view c : Chunks(text)) {
    if (c.size() == 1) {
      ids.push_back(kByteBase + static_cast<unsigned char>(c[0]));
      continue;
    }
    auto it = cache_.find(std::string(c));
    if (it == cache_.end()) it = cache_.emplace(std::string(c), EncodeChunk(c)).first;
    ids.insert(ids.end(), it->second.begin(), it->second.end());
  }
  return ids;
}

std::string Tokenizer::Decode(const std::vector<int>& ids) const {
  std::string s;
  for (int id : ids) {
    if (id >= kNumSpecial && id < vocab_size()) s += pieces_[id];
  }
  return s;
}

std::string Tokenizer::ToJson() const {
  nlohmann::ordered_json j;
  j["type"] = "navidrive-byte-bpe";
  j["version"] = 1;
  j["numbers"] = NumberTokensName(numbers_);
  j["specials"] = {"<pad>", "<s>", "</s>", "<assistant>"};
  j["vocab_size"] = vocab_size();
  nlohmann::json m = nlohmann::json::array();
  for (const auto& [a, b] : merges_) m.push_back({a, b});
  j["merges"] = m;
  return j.dump();
}

Result<Tokenizer> Tokenizer::FromJson(std::string_view json) {
  nlohmann::json j = nlohmann::json::parse(json, nullptr, false);
  if (j.is_discarded() || !j.is_object() || j.value("type", "") != "navidrive-byte-bpe" || !j.contains("merges") ||
      !j["merges"].is_array()) {
    return Status::InvalidData("not a navidrive byte-level BPE tokenizer");
  }
  Tokenizer t;
  // tokenizers saved before the pieces mode have no "numbers" key: digits
  auto mode = ParseNumberTokens(j.value("numbers", "digits"));
  if (!mode.ok()) return mode.status();
  t.numbers_ = *mode;
  int next_id = kByteBase + 256;
  for (const auto& m : j["merges"]) {
    if (!m.is_array() || m.size() != 2 || !m[0].is_number_integer() || !m[1].is_number_integer()) {
      return Status::InvalidData("tokenizer merge {} is malformed", t.merges_.size());
    }
    const int a = m[0], b = m[1];
    if (a < kByteBase || b < kByteBase || a >= next_id || b >= next_id) {
      return Status::InvalidData("tokenizer merge {} refers to an unknown id", t.merges_.size());
    }
    t.merges_.emplace_back(a, b);
    ++next_id;
  }
  if (t.numbers_ == NumberTokens::kPieces) {
    const auto fixed = NumberPieceMerges();
    if (t.merges_.size() < fixed.size() || !std::equal(fixed.begin(), fixed.end(), t.merges_.begin())) {
      return Status::InvalidData("tokenizer in pieces mode does not begin with the number-piece merges");
    }
  }
  t.Build();
  if (j.value("vocab_size", -1) != t.vocab_size()) {
    return Status::InvalidData("tokenizer says vocab_size {} but has {} tokens", j.value("vocab_size", -1),
                               t.vocab_size());
  }
  return t;
}

Result<Tokenizer> Tokenizer::Load(const std::string& path) {
  NAVI_ASSIGN_OR_RETURN(const std::string text, ReadFileToString(path));
  auto t = FromJson(text);
  if (!t.ok()) return t.status().WithContext(path);
  return t;
}

Status Tokenizer::Save(const std::string& path) const { return WriteFileAtomic(path, ToJson()); }

}  // namespace navidrive::driver
