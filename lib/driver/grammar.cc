#include "driver/grammar.h"

#include <cstdlib>
#include <string>

#include "driver/dataset.h"

namespace navidrive::driver {

namespace {

// State = ((wp * 2 + coord) * kPhases + phase) * 8 + counter; wp == 12 is the final state.
enum Phase : int { kSepComma, kSepSpace, kOpen, kNumStart, kAfterMinus, kInt, kDec, kMidSpace, kPhases };

struct S {
  int wp, coord, phase, counter;
};
int Pack(S s) { return ((s.wp * 2 + s.coord) * kPhases + s.phase) * 8 + s.counter; }
S Unpack(int v) {
  S s;
  s.counter = v % 8;
  v /= 8;
  s.phase = v % kPhases;
  v /= kPhases;
  s.coord = v % 2;
  s.wp = v / 2;
  return s;
}
bool Digit(unsigned char c) { return c >= '0' && c <= '9'; }

}  // namespace

// Pack({0, 0, kSepComma, 0}) == 0 is the start state: for wp 0 it expects the first '('.
OutputGrammar::OutputGrammar(int decimals_first, int decimals_second) : d0_(decimals_first), d1_(decimals_second) {}

int OutputGrammar::Step(int state, unsigned char c) const {
  if (state < 0) return kReject;
  S s = Unpack(state);
  if (s.wp >= kNumFuture) return kReject;
  switch (s.phase) {
    case kSepComma:
      if (s.wp == 0) return c == '(' ? Pack({0, 0, kNumStart, 0}) : kReject;  // the start state
      return c == ',' ? Pack({s.wp, 0, kSepSpace, 0}) : kReject;
    case kSepSpace:
      return c == ' ' ? Pack({s.wp, 0, kOpen, 0}) : kReject;
    case kOpen:
      return c == '(' ? Pack({s.wp, 0, kNumStart, 0}) : kReject;
    case kNumStart:
      if (c == '-') return Pack({s.wp, s.coord, kAfterMinus, 0});
      [[fallthrough]];
    case kAfterMinus:
      // no leading zeros: after a first 0 only the point may follow (counter 3: no more digits)
      return Digit(c) ? Pack({s.wp, s.coord, kInt, c == '0' ? 3 : 1}) : kReject;
    case kInt:
      if (Digit(c) && s.counter < 3) return Pack({s.wp, s.coord, kInt, s.counter + 1});
      return c == '.' ? Pack({s.wp, s.coord, kDec, 0}) : kReject;
    case kDec: {
      const int d = s.coord == 0 ? d0_ : d1_;
      if (s.counter < d) return Digit(c) ? Pack({s.wp, s.coord, kDec, s.counter + 1}) : kReject;
      if (s.coord == 0) return c == ',' ? Pack({s.wp, 0, kMidSpace, 0}) : kReject;
      return c == ')' ? Pack({s.wp + 1, 0, kSepComma, 0}) : kReject;
    }
    case kMidSpace:
      return c == ' ' ? Pack({s.wp, 1, kNumStart, 0}) : kReject;
    default:
      return kReject;
  }
}

int OutputGrammar::StepString(int state, std::string_view str) const {
  for (unsigned char c : str) {
    state = Step(state, c);
    if (state < 0) return kReject;
  }
  return state;
}

bool OutputGrammar::IsFinal(int state) const { return state >= 0 && Unpack(state).wp == kNumFuture; }

int OutputGrammar::MaxBytes() const {
  // "(" "-ddd." d0 ", " "-ddd." d1 ")" plus ", " between pairs
  return kNumFuture * (1 + 5 + d0_ + 2 + 5 + d1_ + 1) + (kNumFuture - 1) * 2;
}

const std::vector<int>& OutputGrammar::TokenTransitions(int state, const Tokenizer& tokenizer) {
  auto it = cache_.find(state);
  if (it != cache_.end()) return it->second;
  std::vector<int> next(tokenizer.vocab_size(), kReject);
  for (int id = Tokenizer::kNumSpecial; id < tokenizer.vocab_size(); ++id) {
    next[id] = StepString(state, tokenizer.Piece(id));
  }
  if (IsFinal(state)) next[Tokenizer::kEos] = state;
  return cache_.emplace(state, std::move(next)).first->second;
}

const std::vector<int>& OutputGrammar::AllowedIds(int state, const Tokenizer& tokenizer) {
  auto it = ids_cache_.find(state);
  if (it != ids_cache_.end()) return it->second;
  const std::vector<int>& next = TokenTransitions(state, tokenizer);
  std::vector<int> ids;
  for (int id = 0; id < static_cast<int>(next.size()); ++id) {
    if (next[id] != kReject) ids.push_back(id);
  }
  return ids_cache_.emplace(state, std::move(ids)).first->second;
}

std::optional<std::array<double, 24>> ParsePairs(std::string_view text, int decimals_first, int decimals_second) {
  OutputGrammar g(decimals_first, decimals_second);
  if (!g.IsFinal(g.StepString(g.Start(), text))) return std::nullopt;
  std::array<double, 24> out{};
  std::string s(text);
  const char* p = s.c_str();
  for (int k = 0; k < 24; ++k) {
    while (*p && !(Digit(*p) || *p == '-')) ++p;
    char* end = nullptr;
    out[k] = std::strtod(p, &end);
    if (end == p) return std::nullopt;
    p = end;
  }
  return out;
}

}  // namespace navidrive::driver
