#include "navi/openai.h"

#include <curl/curl.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <random>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "util/logging.h"
#include "util/redact.h"
#include "util/rng.h"

namespace navidrive::navi {

Status SamplingParams::Check() const {
  if (!(temperature >= 0 && temperature <= 2)) {
    return Status::InvalidArgument("--temperature {}: expected 0..2", temperature);
  }
  if (!(top_p > 0 && top_p <= 1)) return Status::InvalidArgument("--top-p {}: expected (0, 1]", top_p);
  if (max_tokens < 1) return Status::InvalidArgument("--max-tokens {}: expected >= 1", max_tokens);
  if (seed < -1) return Status::InvalidArgument("--seed {}: expected -1 (none sent) or >= 0", seed);
  return Status::Ok();
}

Status RetryPolicy::Check() const {
  if (max_retries < 0 || max_retries > 100) {
    return Status::InvalidArgument("--max-retries {}: expected 0..100", max_retries);
  }
  if (!(backoff_base_s >= 0) || !(backoff_max_s >= backoff_base_s)) {
    return Status::InvalidArgument("--backoff-base-s must be >= 0 and <= --backoff-max-s");
  }
  if (!(request_timeout_s > 0) || !(connect_timeout_s > 0)) {
    return Status::InvalidArgument("--timeout-s and --connect-timeout-s must be > 0");
  }
  if (max_reply_bytes < 1024) return Status::InvalidArgument("--max-reply-bytes {}: expected >= 1024", max_reply_bytes);
  return Status::Ok();
}

LatencySummary SummarizeLatencies(std::vector<double> v) {
  LatencySummary s;
  s.n = static_cast<int64_t>(v.size());
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto q = [&](double p) {
    const size_t i = static_cast<size_t>(std::min<double>(v.size() - 1, std::ceil(p * v.size()) - 1));
    return v[i];
  };
  s.p50_s = q(0.50);
  s.p90_s = q(0.90);
  s.p99_s = q(0.99);
  s.max_s = v.back();
  double sum = 0;
  for (double x : v) sum += x;
  s.mean_s = sum / v.size();
  return s;
}

std::string BuildChatRequestJson(const std::string& model, const std::string& system,
                                 const std::vector<ContentPart>& user, const SamplingParams& s) {
  nlohmann::json content = nlohmann::json::array();
  for (const ContentPart& p : user) {
    if (p.is_image) {
      content.push_back({{"type", "image_url"}, {"image_url", {{"url", p.text}}}});
    } else if (!p.text.empty()) {
      content.push_back({{"type", "text"}, {"text", p.text}});
    }
  }
  nlohmann::json messages = nlohmann::json::array();
  if (!system.empty()) messages.push_back({{"role", "system"}, {"content", system}});
  messages.push_back({{"role", "user"}, {"content", std::move(content)}});
  nlohmann::json req = {{"model", model},
                        {"messages", std::move(messages)},
                        {"temperature", s.temperature},
                        {"top_p", s.top_p},
                        {"max_tokens", s.max_tokens},
                        {"n", 1},
                        {"stream", false}};
  if (s.seed >= 0) req["seed"] = s.seed;
  return req.dump();
}

Result<ChatReply> ParseChatResponse(std::string_view body) {
  nlohmann::json j = nlohmann::json::parse(body, nullptr, false);
  if (j.is_discarded()) {
    return Status::InvalidData("malformed JSON reply ({} bytes): {}", body.size(),
                               std::string(body.substr(0, 120)));
  }
  if (!j.is_object()) return Status::InvalidData("reply is not a JSON object");
  auto choices = j.find("choices");
  if (choices == j.end() || !choices->is_array() || choices->empty()) {
    return Status::InvalidData("reply has no choices");
  }
  const nlohmann::json& c0 = (*choices)[0];
  auto msg = c0.find("message");
  if (msg == c0.end() || !msg->is_object()) return Status::InvalidData("reply choice 0 has no message");
  auto content = msg->find("content");
  ChatReply r;
  if (content == msg->end() || content->is_null()) {
    return Status::InvalidData("reply message has no content");
  } else if (content->is_string()) {
    r.content = content->get<std::string>();
  } else if (content->is_array()) {
    for (const auto& part : *content) {
      if (part.is_object() && part.value("type", "") == "text" && part.contains("text") && part["text"].is_string()) {
        r.content += part["text"].get<std::string>();
      }
    }
  } else {
    return Status::InvalidData("reply message content is neither a string nor a list of parts");
  }
  if (auto fr = c0.find("finish_reason"); fr != c0.end() && fr->is_string()) r.finish_reason = fr->get<std::string>();
  if (auto usage = j.find("usage"); usage != j.end() && usage->is_object()) {
    if (auto p = usage->find("prompt_tokens"); p != usage->end() && p->is_number_integer()) r.prompt_tokens = p->get<int64_t>();
    if (auto p = usage->find("completion_tokens"); p != usage->end() && p->is_number_integer()) {
      r.completion_tokens = p->get<int64_t>();
    }
  }
  return r;
}

std::string ErrorBodyMessage(std::string_view body) {
  nlohmann::json j = nlohmann::json::parse(body, nullptr, false);
  if (!j.is_discarded() && j.is_object()) {
    auto e = j.find("error");
    if (e != j.end()) {
      if (e->is_string()) return e->get<std::string>();
      if (e->is_object() && e->contains("message") && (*e)["message"].is_string()) {
        return (*e)["message"].get<std::string>();
      }
    }
    if (j.contains("message") && j["message"].is_string()) return j["message"].get<std::string>();
  }
  std::string s(body.substr(0, 200));
  std::replace(s.begin(), s.end(), '\n', ' ');
  return s.empty() ? "(empty body)" : s;
}

std::string ChatCompletionsUrl(const std::string& endpoint) {
  // The path goes before a query ("...?key=K"): http://h/v1?key=K -> http://h/v1/chat/completions?key=K.
  const size_t scheme = endpoint.find("://");
  const size_t query_at =
      std::min(endpoint.find_first_of("?#", scheme == std::string::npos ? 0 : scheme + 3), endpoint.size());
  const std::string query = endpoint.substr(query_at);
  std::string url = endpoint.substr(0, query_at);
  while (!url.empty() && url.back() == '/') url.pop_back();
  auto ends_with = [&](std::string_view suffix) {
    return url.size() >= suffix.size() && url.compare(url.size() - suffix.size(), suffix.size(), suffix) == 0;
  };
  if (ends_with("/chat/completions")) return url + query;
  if (ends_with("/v1")) return url + "/chat/completions" + query;
  return url + "/v1/chat/completions" + query;
}

namespace {

// Days from 1970-01-01 to y-m-d in the proleptic Gregorian calendar (H. Hinnant's days_from_civil).
int64_t DaysFromCivil(int64_t y, int m, int d) {
  y -= m <= 2 ? 1 : 0;
  const int64_t era = (y >= 0 ? y : y - 399) / 400;
  const int64_t yoe = y - era * 400;
  const int64_t doy = (153 * (m > 2 ? m - 3 : m + 9) + 2) / 5 + d - 1;
  const int64_t doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + doe - 719468;
}

bool IsLeapYear(int64_t y) { return (y % 4 == 0 && y % 100 != 0) || y % 400 == 0; }

// The value of the `digits` decimal digits at text[pos...], or -1 when any is not a digit.
int64_t Digits(std::string_view text, size_t pos, size_t digits) {
  int64_t v = 0;
  for (size_t i = pos; i < pos + digits; ++i) {
    if (text[i] < '0' || text[i] > '9') return -1;
    v = 10 * v + (text[i] - '0');
  }
  return v;
}

std::string_view TrimOws(std::string_view s) {
  auto ows = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; };
  while (!s.empty() && ows(s.front())) s.remove_prefix(1);
  while (!s.empty() && ows(s.back())) s.remove_suffix(1);
  return s;
}

}  // namespace

std::optional<int64_t> ParseImfFixdate(std::string_view t) {
  // "Sun, 06 Nov 1994 08:49:37 GMT": fixed width, 29 characters.
  constexpr std::string_view kDays[] = {"Mon", "Tue", "Wed", "Thu", "Fri", "Sat", "Sun"};
  constexpr std::string_view kMonths[] = {"Jan", "Feb", "Mar", "Apr", "May", "Jun",
                                          "Jul", "Aug", "Sep", "Oct", "Nov", "Dec"};
  if (t.size() != 29 || t.substr(3, 2) != ", " || t[7] != ' ' || t[11] != ' ' || t[16] != ' ' || t[19] != ':' ||
      t[22] != ':' || t.substr(25) != " GMT") {
    return std::nullopt;
  }
  if (std::find(std::begin(kDays), std::end(kDays), t.substr(0, 3)) == std::end(kDays)) return std::nullopt;
  const auto month_it = std::find(std::begin(kMonths), std::end(kMonths), t.substr(8, 3));
  if (month_it == std::end(kMonths)) return std::nullopt;
  const int month = static_cast<int>(month_it - std::begin(kMonths)) + 1;
  const int64_t day = Digits(t, 5, 2), year = Digits(t, 12, 4);
  const int64_t hour = Digits(t, 17, 2), minute = Digits(t, 20, 2), second = Digits(t, 23, 2);
  if (day < 0 || year < 0 || hour < 0 || minute < 0 || second < 0) return std::nullopt;
  constexpr int kMonthDays[] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  const int month_days = kMonthDays[month - 1] + (month == 2 && IsLeapYear(year) ? 1 : 0);
  // Second 60: a leap second, as the grammar allows.
  if (day < 1 || day > month_days || hour > 23 || minute > 59 || second > 60) return std::nullopt;
  return DaysFromCivil(year, month, static_cast<int>(day)) * 86400 + hour * 3600 + minute * 60 + second;
}

Result<double> ParseRetryAfter(std::string_view value, std::chrono::system_clock::time_point now) {
  const std::string_view v = TrimOws(value);
  // delay-seconds is 1*DIGIT; a decimal fraction ("1.5"), which some servers send, is accepted too.
  const size_t dot = v.find('.');
  const std::string_view whole = v.substr(0, dot);
  const std::string_view frac = dot == std::string_view::npos ? std::string_view() : v.substr(dot + 1);
  auto all_digits = [](std::string_view d) {
    return !d.empty() && std::all_of(d.begin(), d.end(), [](char c) { return c >= '0' && c <= '9'; });
  };
  if (all_digits(whole) && (dot == std::string_view::npos || all_digits(frac))) {
    double seconds = 0;  // a double: a long run of digits saturates instead of overflowing
    for (char c : whole) seconds = 10 * seconds + (c - '0');
    double scale = 0.1;
    for (char c : frac) seconds += (c - '0') * scale, scale /= 10;
    return seconds;
  }
  if (const auto date = ParseImfFixdate(v)) {
    const double now_s = std::chrono::duration<double>(now.time_since_epoch()).count();
    return std::max(0.0, static_cast<double>(*date) - now_s);
  }
  return Status::InvalidData("Retry-After '{}': neither delay-seconds nor an HTTP-date (IMF-fixdate, e.g. "
                             "'Wed, 21 Oct 2015 07:28:00 GMT')",
                             std::string(v.substr(0, 60)));
}

void Throttle::PauseUntil(std::chrono::steady_clock::time_point t) {
  std::lock_guard<std::mutex> lock(mu_);
  not_before_ = std::max(not_before_, t);
}

void Throttle::Wait() {
  std::chrono::steady_clock::time_point t;
  {
    std::lock_guard<std::mutex> lock(mu_);
    t = not_before_;
  }
  if (t > std::chrono::steady_clock::now()) std::this_thread::sleep_until(t);
}

namespace {

std::once_flag g_curl_init;

// The reply body, up to a cap: past it the transfer is stopped (CURLE_WRITE_ERROR) and marked.
struct BodySink {
  std::string* body;
  int64_t max_bytes;
  bool over = false;
};

size_t WriteBody(char* data, size_t size, size_t n, void* user) {
  auto* sink = static_cast<BodySink*>(user);
  if (static_cast<int64_t>(sink->body->size() + size * n) > sink->max_bytes) {
    sink->over = true;
    return 0;
  }
  sink->body->append(data, size * n);
  return size * n;
}

// Keeps the value of a Retry-After header (the last one, without the line break) in *user.
size_t ReadHeader(char* data, size_t size, size_t n, void* user) {
  std::string_view line(data, size * n);
  constexpr std::string_view kName = "retry-after:";
  if (line.size() > kName.size()) {
    bool same = true;
    for (size_t i = 0; i < kName.size() && same; ++i) same = std::tolower(static_cast<unsigned char>(line[i])) == kName[i];
    if (same) *static_cast<std::optional<std::string>*>(user) = std::string(line.substr(kName.size()));
  }
  return size * n;
}

bool IsTransient(CURLcode c) {
  switch (c) {
    case CURLE_OPERATION_TIMEDOUT:
    case CURLE_COULDNT_CONNECT:
    case CURLE_RECV_ERROR:
    case CURLE_SEND_ERROR:
    case CURLE_GOT_NOTHING:
    case CURLE_PARTIAL_FILE:
    case CURLE_COULDNT_RESOLVE_HOST:
      return true;
    default:
      return false;
  }
}

void RedactSecret(const std::string& secret, std::string* text) {
  if (secret.empty()) return;
  static constexpr std::string_view kRedacted = "[redacted API key]";
  for (size_t at = text->find(secret); at != std::string::npos; at = text->find(secret, at + kRedacted.size())) {
    text->replace(at, secret.size(), kRedacted);
  }
}

}  // namespace

struct ChatClient::Impl {
  std::string url;
  std::string shown_url;  // url without its credentials: what logs and errors say
  std::vector<std::string> url_secrets;
  std::string api_key;
  RetryPolicy policy;
  Throttle* throttle = nullptr;
  CURL* curl = nullptr;
  curl_slist* headers = nullptr;
  Rng rng{std::random_device{}()};

  // What one attempt got back: a curl failure, or an HTTP status with its body.
  struct Attempt {
    CURLcode rc = CURLE_OK;
    std::string curl_error;
    long http_status = 0;
    std::string body;
    std::optional<std::string> retry_after;
    double latency_s = 0;
  };
  Attempt Post(const std::string& request_json);
  double RetryDelay(int attempt, const std::optional<std::string>& retry_after);

  ~Impl() {
    if (headers) curl_slist_free_all(headers);
    if (curl) curl_easy_cleanup(curl);
  }
};

ChatClient::~ChatClient() = default;

Result<std::unique_ptr<ChatClient>> ChatClient::Create(std::string url, std::string api_key, RetryPolicy policy,
                                                       Throttle* throttle) {
  std::call_once(g_curl_init, [] { curl_global_init(CURL_GLOBAL_DEFAULT); });
  std::unique_ptr<ChatClient> c(new ChatClient());
  c->impl_ = std::make_unique<Impl>();
  Impl& m = *c->impl_;
  m.url = std::move(url);
  m.shown_url = RedactUrl(m.url);
  m.url_secrets = UrlSecrets(m.url);
  m.api_key = std::move(api_key);
  m.policy = policy;
  m.throttle = throttle;
  m.curl = curl_easy_init();
  if (!m.curl) return Status::Internal("curl_easy_init failed");
  m.headers = curl_slist_append(m.headers, "Content-Type: application/json");
  m.headers = curl_slist_append(m.headers, "Expect:");  // no 100-continue round trip for large bodies
  if (!m.api_key.empty()) m.headers = curl_slist_append(m.headers, ("Authorization: Bearer " + m.api_key).c_str());
  return c;
}

ChatClient::Impl::Attempt ChatClient::Impl::Post(const std::string& request_json) {
  Attempt a;
  char errbuf[CURL_ERROR_SIZE] = {0};
  CURL* h = curl;
  curl_easy_setopt(h, CURLOPT_URL, url.c_str());
  curl_easy_setopt(h, CURLOPT_POST, 1L);
  curl_easy_setopt(h, CURLOPT_POSTFIELDS, request_json.data());
  curl_easy_setopt(h, CURLOPT_POSTFIELDSIZE_LARGE, static_cast<curl_off_t>(request_json.size()));
  curl_easy_setopt(h, CURLOPT_HTTPHEADER, headers);
  curl_easy_setopt(h, CURLOPT_WRITEFUNCTION, WriteBody);
  BodySink sink{&a.body, policy.max_reply_bytes};
  curl_easy_setopt(h, CURLOPT_WRITEDATA, &sink);
  curl_easy_setopt(h, CURLOPT_HEADERFUNCTION, ReadHeader);
  curl_easy_setopt(h, CURLOPT_HEADERDATA, &a.retry_after);
  curl_easy_setopt(h, CURLOPT_ERRORBUFFER, errbuf);
  curl_easy_setopt(h, CURLOPT_TIMEOUT_MS, static_cast<long>(policy.request_timeout_s * 1000));
  curl_easy_setopt(h, CURLOPT_CONNECTTIMEOUT_MS, static_cast<long>(policy.connect_timeout_s * 1000));
  curl_easy_setopt(h, CURLOPT_NOSIGNAL, 1L);
  // gzip only, as the OpenAI SDKs ask: replies are small, and brotli at a server's default quality
  // (11, e.g. cpp-httplib) costs milliseconds of server CPU per reply.
  curl_easy_setopt(h, CURLOPT_ACCEPT_ENCODING, "gzip");
  const auto t0 = std::chrono::steady_clock::now();
  a.rc = curl_easy_perform(h);
  a.latency_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (sink.over) {
    a.curl_error = fmt::format("the reply passed {} bytes (--max-reply-bytes): not read further", policy.max_reply_bytes);
    a.body.clear();
  } else if (a.rc != CURLE_OK) {
    a.curl_error = fmt::format("{} ({})", errbuf[0] ? errbuf : curl_easy_strerror(a.rc), curl_easy_strerror(a.rc));
  } else {
    curl_easy_getinfo(h, CURLINFO_RESPONSE_CODE, &a.http_status);
  }
  // A server (or a proxy) that echoes the request's headers must not put the key into the reply
  // text, the error column or the logs: everything read back is cleaned here, before any use.
  RedactSecret(api_key, &a.body);
  RedactSecret(api_key, &a.curl_error);
  if (a.retry_after) RedactSecret(api_key, &*a.retry_after);
  for (std::string* text : {&a.body, &a.curl_error}) RedactSecrets(url_secrets, text);
  if (a.retry_after) RedactSecrets(url_secrets, &*a.retry_after);
  return a;
}

// Exponential backoff with jitter, or longer when the server's Retry-After asks (up to backoff_max_s); a
// Retry-After also pauses the run's other clients through the throttle.
double ChatClient::Impl::RetryDelay(int attempt, const std::optional<std::string>& retry_after_header) {
  double delay = std::min(policy.backoff_max_s, policy.backoff_base_s * std::pow(2.0, attempt));
  delay *= rng.Uniform(0.5, 1.0);
  double retry_after = -1;
  if (retry_after_header) {
    auto parsed = ParseRetryAfter(*retry_after_header, std::chrono::system_clock::now());
    if (parsed.ok()) {
      retry_after = *parsed;
    } else {
      log::Warn("{}: {}; using the backoff instead", shown_url, parsed.status().message());
    }
  }
  // --backoff-max-s bounds every wait, the server's included: a user who says 5 s means it.
  const double cap = policy.backoff_max_s;
  if (retry_after > cap) {
    log::Warn("{}: Retry-After asks for {:.0f} s; waiting {:.0f} s (the cap, --backoff-max-s)", shown_url, retry_after, cap);
  }
  if (retry_after >= 0) {
    const double ra = std::min(retry_after, cap);
    delay = std::max(delay, ra);
    if (throttle) {
      throttle->PauseUntil(std::chrono::steady_clock::now() +
                           std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                               std::chrono::duration<double>(ra)));
    }
  }
  return delay;
}

Result<ChatReply> ChatClient::Complete(const std::string& request_json, CallStats* stats) {
  Impl& m = *impl_;
  CallStats ignored;
  CallStats& st = stats ? *stats : ignored;
  std::string last_error;
  for (int attempt = 0; attempt <= m.policy.max_retries; ++attempt) {
    if (m.throttle) m.throttle->Wait();
    const Impl::Attempt a = m.Post(request_json);
    ++st.attempts;
    if (a.rc != CURLE_OK) {
      last_error = a.curl_error;
      ++st.transport_errors;
      if (!IsTransient(a.rc)) return Status::IOError("{}: {}", m.shown_url, last_error);
    } else {
      st.latencies_s.push_back(a.latency_s);
      if (a.http_status >= 200 && a.http_status < 300) {
        auto reply = ParseChatResponse(a.body);
        if (!reply.ok()) return Status::InvalidData("{}: {}", m.shown_url, reply.status().message());
        return reply;
      }
      last_error = fmt::format("HTTP {}: {}", a.http_status, ErrorBodyMessage(a.body));
      if (a.http_status == 429) {
        ++st.http_429;
      } else if (a.http_status >= 500) {
        ++st.http_5xx;
      } else if (a.http_status != 408) {
        return Status::IOError("{}: {}", m.shown_url, last_error);
      }
    }
    if (attempt == m.policy.max_retries) break;
    const double delay = m.RetryDelay(attempt, a.retry_after);
    log::Debug("{}: attempt {} failed ({}); retrying in {:.2f} s", m.shown_url, attempt + 1, last_error, delay);
    ++st.retries;
    std::this_thread::sleep_for(std::chrono::duration<double>(delay));
  }
  return Status::IOError("{}: giving up after {} attempts; last error: {}", m.shown_url, m.policy.max_retries + 1,
                         last_error);
}

}  // namespace navidrive::navi
