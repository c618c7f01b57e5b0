#include "driver/data/grammar.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>

#include <fmt/format.h>

#include "action/kinematics.h"
#include "driver/data/dataset.h"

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

std::optional<std::array<double, kTargetValues>> ParsePairs(std::string_view text, int decimals_first, int decimals_second) {
  OutputGrammar g(decimals_first, decimals_second);
  if (!g.IsFinal(g.StepString(g.Start(), text))) return std::nullopt;
  std::array<double, kTargetValues> out{};
  std::string s(text);
  const char* p = s.c_str();
  for (int k = 0; k < kTargetValues; ++k) {
    while (*p && !(Digit(*p) || *p == '-')) ++p;
    char* end = nullptr;
    out[k] = std::strtod(p, &end);
    if (end == p) return std::nullopt;
    p = end;
  }
  return out;
}

namespace {

int64_t Pow10(int n) {
  int64_t p = 1;
  while (n-- > 0) p *= 10;
  return p;
}

// Values in units may differ from the bound's real ends by rounding only: 1e-6 units of slack.
constexpr double kSlack = 1e-6;
int64_t CeilUnits(double v) { return static_cast<int64_t>(std::ceil(v - kSlack)); }
int64_t FloorUnits(double v) { return static_cast<int64_t>(std::floor(v + kSlack)); }

// Whether some completion of the number's digits so far lies in [lo, hi] (units of 10^-d). The
// grammar's numbers: -?(0|[1-9][0-9]{0,2})\.[0-9]{d}.
bool CanComplete(const StepBound::Row& r, int d, int64_t lo, int64_t hi) {
  const auto hits = [&](int64_t mag_lo, int64_t mag_hi) {
    const int64_t a = r.negative ? -mag_hi : mag_lo, b = r.negative ? -mag_lo : mag_hi;
    return std::max(a, lo) <= std::min(b, hi);
  };
  const int64_t unit = Pow10(d);
  if (r.point) {
    const int64_t scale = Pow10(d - r.dec_digits), base = r.int_value * unit + r.dec_value * scale;
    return hits(base, base + scale - 1);
  }
  if (r.int_digits == 0) return hits(0, 1000 * unit - 1);  // nothing or only the sign yet
  if (r.int_value == 0) return hits(0, unit - 1);          // "0": only the point may follow
  for (int more = 0; r.int_digits + more <= 3; ++more) {
    const int64_t s = Pow10(more);
    if (hits(r.int_value * s * unit, (r.int_value + 1) * s * unit - 1)) return true;
  }
  return false;
}

}  // namespace

StepBound::StepBound(double max_step_m, Target target) : max_step_m_(max_step_m), target_(target) {}

int StepBound::Decimals(int number) const { return target_ == Target::kActions && number % 2 == 1 ? 3 : 2; }

StepBound::Row StepBound::Start(double speed_mps) const {
  Row r;
  r.speed_mps = speed_mps;
  return r;
}

bool StepBound::Reachable(double speed_mps) const {
  return target_ == Target::kWaypoints || std::abs(speed_mps) * action::kDtS <= 2 * max_step_m_ * (1 + 1e-12);
}

std::pair<int64_t, int64_t> StepBound::Interval(const Row& r) const {
  constexpr int64_t kAny = std::numeric_limits<int64_t>::max() / 4;
  if (r.number >= 2 * kNumFuture) return {1, 0};
  if (target_ == Target::kActions) {
    if (r.number % 2 == 1) return {-kAny, kAny};  // kappa does not change the step's length
    const double dt = action::kDtS, v = r.speed_mps;
    const double reach = 2 * max_step_m_ / dt - std::abs(v);  // the most |v'| may be
    return {CeilUnits(100 * (-reach - v) / dt), FloorUnits(100 * (reach - v) / dt)};
  }
  const double b = 100 * max_step_m_;
  if (r.number % 2 == 0) return {CeilUnits(r.prev_x - b), FloorUnits(r.prev_x + b)};
  const double dx = static_cast<double>(r.x - r.prev_x), left = b * b - dx * dx;
  if (left < -kSlack) return {1, 0};
  const double dy = std::sqrt(std::max(0.0, left));
  return {CeilUnits(r.prev_y - dy), FloorUnits(r.prev_y + dy)};
}

bool StepBound::Complete(Row* r) const {
  const int64_t v = (r->negative ? -1 : 1) * (r->int_value * Pow10(Decimals(r->number)) + r->dec_value);
  const auto [lo, hi] = Interval(*r);
  const bool within = lo <= v && v <= hi;
  if (target_ == Target::kActions) {
    if (r->number % 2 == 0) r->speed_mps += static_cast<double>(v) / 100 * action::kDtS;  // as IntegrateXy does
  } else if (r->number % 2 == 0) {
    r->x = v;
  } else {
    r->prev_x = r->x, r->prev_y = v;
  }
  r->negative = r->point = false;
  r->int_digits = r->dec_digits = 0;
  r->int_value = r->dec_value = 0;
  ++r->number;
  return within;
}

bool StepBound::Feed(std::string_view bytes, Row* r) const {
  bool within = true;
  for (unsigned char c : bytes) {
    if (r->number >= 2 * kNumFuture) break;
    if (c == '-') {
      r->negative = true;
    } else if (c == '.') {
      r->point = true;
    } else if (Digit(c)) {
      const int d = c - '0';
      if (r->point) {
        r->dec_value = 10 * r->dec_value + d, ++r->dec_digits;
        if (r->dec_digits == Decimals(r->number)) within = Complete(r) && within;
      } else {
        r->int_value = 10 * r->int_value + d, ++r->int_digits;
      }
    }  // separators: the number ends at its last decimal
  }
  const bool started = r->negative || r->int_digits > 0;
  if (!within || !started || r->number >= 2 * kNumFuture) return within;
  const auto [lo, hi] = Interval(*r);
  return CanComplete(*r, Decimals(r->number), lo, hi);
}

std::array<double, kTargetValues> StepBound::Clamp(const std::array<double, kTargetValues>& pairs, double speed_mps) const {
  std::array<double, kTargetValues> out = pairs;
  Row r = Start(speed_mps);
  for (int n = 0; n < 2 * kNumFuture; ++n) {
    const int64_t unit = Pow10(Decimals(n));
    int64_t v = std::llround(out[n] * static_cast<double>(unit));
    const auto [lo, hi] = Interval(r);
    const bool y_too_far = target_ == Target::kWaypoints && n % 2 == 1 && !(lo <= v && v <= hi);
    if (y_too_far) {
      // back along the step onto the circle; the offsets rounded toward the waypoint before
      const double dx = static_cast<double>(r.x - r.prev_x), dy = static_cast<double>(v - r.prev_y);
      const double f = 100 * max_step_m_ / std::hypot(dx, dy);
      r.x = r.prev_x + static_cast<int64_t>(std::trunc(dx * f));
      v = r.prev_y + static_cast<int64_t>(std::trunc(dy * f));
      out[n - 1] = static_cast<double>(r.x) / 100;
    } else if (n % 2 == 0 && lo <= hi && target_ == Target::kActions) {
      v = std::clamp(v, lo, hi);
    }
    out[n] = static_cast<double>(v) / static_cast<double>(unit);
    r.negative = v < 0, r.int_value = std::abs(v) / unit, r.dec_value = std::abs(v) % unit;
    r.point = true, r.dec_digits = Decimals(n);
    Complete(&r);
  }
  return out;
}

double LargestStepM(const double* xy, int stride) {
  double px = 0, py = 0, largest = 0;
  for (int i = 0; i < kNumFuture; ++i) {
    const double x = xy[stride * i], y = xy[stride * i + 1];
    largest = std::max(largest, std::hypot(x - px, y - py));
    px = x, py = y;
  }
  return largest;
}

TruthSteps CountTruthSteps(const std::vector<Example>& examples, double max_step_m) {
  TruthSteps t;
  for (const Example& e : examples) {
    const double step = LargestStepM(e.wp_future.data(), 3);
    ++t.clips;
    if (step > max_step_m) ++t.over;
    if (step > t.largest_m || t.largest_token.empty()) t.largest_m = step, t.largest_token = e.token;
  }
  return t;
}

std::string TruthStepsWarning(const TruthSteps& t, double max_step_m) {
  if (t.clips == 0 || 100 * t.over <= t.clips) return "";
  return fmt::format(
      "{} of {} training clips ({:.1f} %) move more than --max-step-m {} m between consecutive waypoints in their "
      "own truth (the longest step: {:.2f} m, clip {}); predict will not write such steps: raise --max-step-m if "
      "they are real",
      t.over, t.clips, 100.0 * static_cast<double>(t.over) / static_cast<double>(t.clips), max_step_m, t.largest_m,
      t.largest_token);
}

}  // namespace navidrive::driver
