// import-navidrive's parse of one record line (simdjson on demand), field by field.
#include <charconv>
#include <cmath>

#include <fmt/core.h>
#include <simdjson.h>

#include "command/command.h"
#include "release/navidrive_jsonl.h"

namespace navidrive::release {

using namespace navidrive::clip;

namespace {

// Parses "(a, b, c), (d, e, f)" into exactly `n` tuples of `arity` numbers.
bool ParseTuples(std::string_view s, int arity, double* out, int* count, int max_tuples) {
  int tuples = 0;
  size_t i = 0;
  auto skip_ws = [&] {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t' || s[i] == '\n')) ++i;
  };
  skip_ws();
  while (i < s.size()) {
    if (s[i] != '(') return false;
    ++i;
    if (tuples >= max_tuples) return false;
    for (int k = 0; k < arity; ++k) {
      skip_ws();
      const char* begin = s.data() + i;
      double v;
      auto [p, ec] = std::from_chars(begin, s.data() + s.size(), v);
      if (ec != std::errc()) return false;
      out[tuples * arity + k] = v;
      i = p - s.data();
      skip_ws();
      if (k + 1 < arity) {
        if (i >= s.size() || s[i] != ',') return false;
        ++i;
      }
    }
    if (i >= s.size() || s[i] != ')') return false;
    ++i;
    ++tuples;
    skip_ws();
    if (i < s.size()) {
      if (s[i] != ',') return false;
      ++i;
      skip_ws();
    }
  }
  *count = tuples;
  return true;
}

using simdjson::ondemand::value;

// The required fields a record has shown so far ("command" is optional).
struct SeenFields {
  bool token = false, past = false, future = false, vel = false, acc = false, yr = false;
};

Status Bad(std::string_view key, simdjson::error_code e) {
  return Status::InvalidData("field '{}': {}", key, simdjson::error_message(e));
}

// A 1-element list in the released files; a plain string is accepted too. The last element is
// the current keyframe's.
Status ParseToken(value& v, NavidriveRecord* rec, SeenFields* seen) {
  simdjson::ondemand::json_type type;
  if (auto e = v.type().get(type)) return Bad("token", e);
  std::string_view s;
  if (type == simdjson::ondemand::json_type::array) {
    simdjson::ondemand::array a;
    if (auto e = v.get_array().get(a)) return Bad("token", e);
    int n = 0;
    for (auto item : a) {
      if (auto e = item.get_string().get(s)) return Bad("token", e);
      ++n;
    }
    if (n == 0) return Status::InvalidData("field 'token': empty list");
  } else if (auto e = v.get_string().get(s)) {
    return Bad("token", e);
  }
  rec->token = std::string(s);
  if (rec->token.empty()) return Status::InvalidData("field 'token' is present but empty");
  seen->token = true;
  return Status::Ok();
}

Status ParseCommandField(value& v, NavidriveRecord* rec, std::string* why) {
  std::string_view s;
  if (auto e = v.get_string().get(s)) return Bad("command", e);
  *why = "unknown command";
  NAVI_ASSIGN_OR_RETURN(command::Command c, command::ParseCommand(s));
  rec->command = std::string(command::CommandName(c));
  return Status::Ok();
}

// "(x, y, yaw), ..." or "(x, y), ..." with exactly kNumPast or kNumFuture tuples; without yaw
// the record is flagged and YawFromPath fills it once both fields are read.
Status ParseWaypoints(std::string_view key, value& v, NavidriveRecord* rec, SeenFields* seen) {
  std::string_view s;
  if (auto e = v.get_string().get(s)) return Bad(key, e);
  const bool past = key == "wp_past";
  const int want = past ? kNumPast : kNumFuture;
  double* out = past ? rec->wp_past.data() : rec->wp_future.data();
  double buf[kFutureWidth];
  int n = 0;
  if (ParseTuples(s, kValuesPerWaypoint, buf, &n, want) && n == want) {
    std::copy(buf, buf + kValuesPerWaypoint * want, out);
  } else if (ParseTuples(s, 2, buf, &n, want) && n == want) {
    for (int i = 0; i < want; ++i) {
      out[kValuesPerWaypoint * i] = buf[2 * i];
      out[kValuesPerWaypoint * i + 1] = buf[2 * i + 1];
    }
    rec->yaw_from_path = true;
  } else {
    return Status::InvalidData("field '{}': expected {} (x, y, yaw) or (x, y) tuples", key, want);
  }
  (past ? seen->past : seen->future) = true;
  return Status::Ok();
}

Status ParseAccel(value& v, NavidriveRecord* rec, SeenFields* seen) {
  simdjson::ondemand::array a;
  if (auto e = v.get_array().get(a)) return Bad("acc_val", e);
  int n = 0;
  for (auto item : a) {
    double d;
    if (auto e = item.get_double().get(d)) return Bad("acc_val", e);
    if (n < 2) rec->acc_val[n] = d;
    ++n;
  }
  if (n != 2) return Status::InvalidData("field 'acc_val': expected 2 numbers, got {}", n);
  seen->acc = true;
  return Status::Ok();
}

// "action_past" / "action_future": "(a, k), ..." pairs.
Status ParseActionPairs(value& v, const char* field, std::vector<std::array<double, 2>>* out) {
  std::string_view s;
  if (auto e = v.get_string().get(s)) return Bad(field, e);
  double buf[2 * 64];
  int n = 0;
  if (!ParseTuples(s, 2, buf, &n, 64)) return Status::InvalidData("field '{}': expected (a, k) tuples", field);
  out->resize(n);
  for (int i = 0; i < n; ++i) (*out)[i] = {buf[2 * i], buf[2 * i + 1]};
  return Status::Ok();
}

Status ParseImagePaths(value& v, NavidriveRecord* rec) {
  simdjson::ondemand::array a;
  if (auto e = v.get_array().get(a)) return Bad("image_paths", e);
  for (auto item : a) {
    std::string_view s;
    if (auto e = item.get_string().get(s)) return Bad("image_paths", e);
    rec->image_paths.emplace_back(s);
  }
  return Status::Ok();
}

// Reasoning longer than this is not a Navigator's answer (the released ones are under 4 kB).
constexpr size_t kMaxReasonBytes = 64 << 10;

// The reasoning: a list of texts (joined by a blank line) or one text. Anything else (an empty
// text or list, another type, over kMaxReasonBytes) is refused, or with skip_bad_reason the row
// keeps no reasoning and is flagged.
Status ParseReasons(value& v, NavidriveRecord* rec, bool skip_bad_reason, std::string* why) {
  simdjson::ondemand::json_type type;
  if (auto e = v.type().get(type)) return Bad("reasons", e);
  const bool text = type == simdjson::ondemand::json_type::string;
  const bool list = type == simdjson::ondemand::json_type::array;
  std::string joined;
  std::string_view s;
  int texts = 0;
  bool empty_text = false;
  if (list) {
    simdjson::ondemand::array a;
    if (auto e = v.get_array().get(a)) return Bad("reasons", e);
    for (auto item : a) {
      if (auto e = item.get_string().get(s)) return Bad("reasons", e);
      empty_text = empty_text || s.empty();
      joined += (texts++ > 0 ? "\n\n" : "") + std::string(s);
    }
  } else if (text) {
    if (auto e = v.get_string().get(s)) return Bad("reasons", e);
    joined = std::string(s);
    texts = 1;
    empty_text = s.empty();
  }
  const bool usable = texts > 0 && !empty_text;
  if (usable && joined.size() <= kMaxReasonBytes) {
    rec->reason = std::move(joined);
    return Status::Ok();
  }
  const std::string detail = usable   ? fmt::format("{} bytes, over the {} kB limit", joined.size(), kMaxReasonBytes >> 10)
                             : text || list ? std::string("an empty text")
                                            : std::string("neither a text nor a list of texts");
  if (!skip_bad_reason) {
    *why = "bad reasons";
    return Status::InvalidData("field 'reasons': {} (--on-bad-reason skip keeps such rows without reasoning)", detail);
  }
  rec->bad_reason = true;
  rec->reason.reset();
  return Status::Ok();
}

// One field of a record; fields the layout does not know are skipped.
Status ParseField(std::string_view key, value& v, NavidriveRecord* rec, SeenFields* seen, std::string* why,
                  bool skip_bad_reason) {
  if (key == "token") return ParseToken(v, rec, seen);
  if (key == "command") return ParseCommandField(v, rec, why);
  if (key == "wp_past" || key == "wp_future") return ParseWaypoints(key, v, rec, seen);
  if (key == "vel_val" || key == "yr_val") {
    const bool vel = key == "vel_val";
    if (auto e = v.get_double().get(vel ? rec->vel_val : rec->yr_val)) return Bad(key, e);
    (vel ? seen->vel : seen->yr) = true;
    return Status::Ok();
  }
  if (key == "acc_val") return ParseAccel(v, rec, seen);
  if (key == "action_future") return ParseActionPairs(v, "action_future", &rec->action_future);
  if (key == "action_past") return ParseActionPairs(v, "action_past", &rec->action_past);
  if (key == "image_paths") return ParseImagePaths(v, rec);
  if (key == "reasons") return ParseReasons(v, rec, skip_bad_reason, why);
  return Status::Ok();
}

Status CheckRequired(const SeenFields& seen, std::string* why) {
  // "command" is optional: the Gemini records have none (ImportNavidrive derives it).
  for (const auto& [has, name] : {std::pair{seen.token, "token"}, {seen.past, "wp_past"}, {seen.future, "wp_future"},
                                  {seen.vel, "vel_val"}, {seen.acc, "acc_val"}, {seen.yr, "yr_val"}}) {
    if (!has) {
      *why = fmt::format("missing {}", name);
      return Status::InvalidData("missing field '{}'", name);
    }
  }
  why->clear();
  return Status::Ok();
}

}  // namespace

Status ParseNavidriveLine(std::string_view line, NavidriveRecord* rec, std::string* why, bool skip_bad_reason) {
  thread_local simdjson::ondemand::parser parser;
  simdjson::padded_string padded(line);
  simdjson::ondemand::document doc;
  simdjson::ondemand::object obj;
  *why = "malformed JSON";
  if (auto e = parser.iterate(padded).get(doc)) return Status::InvalidData("{}", simdjson::error_message(e));
  if (auto e = doc.get_object().get(obj)) return Status::InvalidData("{}", simdjson::error_message(e));
  SeenFields seen;
  for (auto field_result : obj) {
    simdjson::ondemand::field field;
    *why = "malformed JSON";
    if (auto e = std::move(field_result).get(field)) return Status::InvalidData("{}", simdjson::error_message(e));
    std::string_view key;
    if (auto e = field.unescaped_key().get(key)) return Status::InvalidData("{}", simdjson::error_message(e));
    *why = fmt::format("malformed {}", key);
    NAVI_RETURN_IF_ERROR(ParseField(key, field.value(), rec, &seen, why, skip_bad_reason));
  }
  NAVI_RETURN_IF_ERROR(CheckRequired(seen, why));
  if (rec->yaw_from_path) YawFromPath(rec->wp_past.data(), rec->wp_future.data());
  return Status::Ok();
}

void YawFromPath(double* wp_past, double* wp_future) {
  constexpr double kMinStepM = 0.05;
  constexpr int w = kValuesPerWaypoint;
  double x = 0, y = 0, yaw = 0;  // the ego origin, facing x
  for (int i = 0; i < kNumFuture; ++i) {
    double* p = wp_future + w * i;
    if (std::hypot(p[0] - x, p[1] - y) >= kMinStepM) yaw = std::atan2(p[1] - y, p[0] - x);
    p[2] = yaw;
    x = p[0], y = p[1];
  }
  x = 0, y = 0, yaw = 0;
  for (int i = kNumPast - 1; i >= 0; --i) {
    double* p = wp_past + w * i;
    if (std::hypot(x - p[0], y - p[1]) >= kMinStepM) yaw = std::atan2(y - p[1], x - p[0]);
    p[2] = yaw;
    x = p[0], y = p[1];
  }
}

}  // namespace navidrive::release
