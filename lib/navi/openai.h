// A client of the OpenAI-compatible chat completions API (/v1/chat/completions, as vLLM, SGLang,
// llama.cpp server, Ollama, LM Studio and hosted endpoints serve it), on libcurl: one client per
// worker thread (a curl easy handle keeps its connection alive), retries with exponential backoff
// and jitter on 429 (honouring Retry-After), 408, 5xx, timeouts and dropped connections; every
// other 4xx and malformed replies fail at once.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "util/status.h"

namespace navidrive::navi {

struct SamplingParams {
  double temperature = 0.0;
  double top_p = 1.0;
  int max_tokens = 512;
  int64_t seed = -1;  // -1: not sent
  Status Check() const;
};

struct RetryPolicy {
  int max_retries = 5;            // attempts = 1 + max_retries
  double backoff_base_s = 0.5;    // delay before retry k (0-based): base * 2^k, times a jitter in [0.5, 1]
  double backoff_max_s = 30.0;    // also caps a server's Retry-After (either form; logged)
  double request_timeout_s = 120.0;
  double connect_timeout_s = 10.0;
  // A reply longer than this is cut off and the request fails (a server gone wrong, not an answer:
  // a Navigator's reply is a few kB).
  int64_t max_reply_bytes = 8ll << 20;
  Status Check() const;
};

// One part of the user message: text, or an image (a data URI).
struct ContentPart {
  bool is_image = false;
  std::string text;  // text, or the data URI
};

std::string BuildChatRequestJson(const std::string& model, const std::string& system,
                                 const std::vector<ContentPart>& user, const SamplingParams& sampling);

struct ChatReply {
  std::string content;
  int64_t prompt_tokens = 0;
  int64_t completion_tokens = 0;
  std::string finish_reason;
};

// choices[0].message.content (a string, or a list of text parts) and usage.
Result<ChatReply> ParseChatResponse(std::string_view body);
// The message of an OpenAI-style error body {"error": {"message": ...}} (or the body, shortened).
std::string ErrorBodyMessage(std::string_view body);

// "http://h:8000" -> "http://h:8000/v1/chat/completions"; ".../v1" -> ".../v1/chat/completions";
// a URL already ending in /chat/completions is kept.
std::string ChatCompletionsUrl(const std::string& endpoint);

// An IMF-fixdate (RFC 9110 section 5.6.7, "Sun, 06 Nov 1994 08:49:37 GMT") as seconds since
// the Unix epoch; nullopt when `text` is not one (wrong shape, unknown day or month name, a day
// the month lacks, a time out of range, a zone other than GMT). The day name is not checked
// against the date.
std::optional<int64_t> ParseImfFixdate(std::string_view text);

// The wait a Retry-After header value asks for, in seconds (RFC 9110 section 10.2.3): either
// delay-seconds (1*DIGIT; a decimal fraction is accepted too) or an HTTP-date, which counts from
// `now` and is clamped at 0 when it has passed. Surrounding whitespace is ignored. Not capped
// here (the client applies RetryPolicy::backoff_max_s). An error names the value when it is
// neither form.
Result<double> ParseRetryAfter(std::string_view value, std::chrono::system_clock::time_point now);

// Shared by the clients of one run: after a 429 with Retry-After, nobody sends before it passes.
class Throttle {
 public:
  void PauseUntil(std::chrono::steady_clock::time_point t);
  void Wait();

 private:
  std::mutex mu_;
  std::chrono::steady_clock::time_point not_before_{};
};

struct CallStats {
  int attempts = 0;
  int retries = 0;
  int http_429 = 0;
  int http_5xx = 0;
  int transport_errors = 0;  // timeouts, refused or dropped connections
  std::vector<double> latencies_s;  // of every attempt that got a reply
};

// Nearest-rank quantiles of request latencies, for the run's summary.
struct LatencySummary {
  int64_t n = 0;
  double p50_s = 0, p90_s = 0, p99_s = 0, max_s = 0, mean_s = 0;
};
LatencySummary SummarizeLatencies(std::vector<double> seconds);

class ChatClient {
 public:
  static Result<std::unique_ptr<ChatClient>> Create(std::string url, std::string api_key, RetryPolicy policy,
                                                    Throttle* throttle);
  ~ChatClient();
  ChatClient(const ChatClient&) = delete;
  ChatClient& operator=(const ChatClient&) = delete;

  // POSTs `request_json`, retrying per the policy. Adds to *stats.
  Result<ChatReply> Complete(const std::string& request_json, CallStats* stats);

 private:
  ChatClient() = default;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace navidrive::navi
