// FakeOpenAiServer: a protocol test double of an OpenAI-compatible chat completions server, run
// inside the test process on 127.0.0.1 (cpp-httplib). It answers POST /v1/chat/completions in the
// real API's shape (choices[0].message.content, finish_reason, usage.prompt_tokens /
// completion_tokens; errors as {"error": {"message", "type", "code"}}) and can be told, per
// request, to be slow, to fail with a status (429 with Retry-After, 500, 503, 400), to send a
// malformed body, or to drop the connection mid-reply. It records every request it saw.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

namespace navidrive::navi::testing {

struct FakeReply {
  int status = 200;
  std::string content = "Perception: a clear road.\n\nAction: Keep straight.\n\nReasoning: nothing is in the way.";
  std::string raw_body;          // when set, sent as is instead of the JSON built from content
  double delay_s = 0;            // sleep before answering
  double retry_after_s = -1;     // >= 0: a Retry-After header of delay-seconds
  std::string retry_after;       // when set, a Retry-After header with this value as is (an HTTP-date, junk)
  bool drop_connection = false;  // send headers and part of the body, then close
  int64_t prompt_tokens = 1200;
  int64_t completion_tokens = 80;
};

class FakeOpenAiServer {
 public:
  // index: 0-based arrival order of the request; request: its parsed JSON body (null if invalid).
  using Behaviour = std::function<FakeReply(int index, const nlohmann::json& request)>;

  explicit FakeOpenAiServer(Behaviour behaviour, int threads = 64);
  ~FakeOpenAiServer();
  FakeOpenAiServer(const FakeOpenAiServer&) = delete;
  FakeOpenAiServer& operator=(const FakeOpenAiServer&) = delete;

  int port() const { return port_; }
  std::string endpoint() const;  // http://127.0.0.1:<port>/v1
  int requests() const { return count_.load(); }
  // Bodies and Authorization headers, in arrival order.
  std::vector<nlohmann::json> bodies() const;
  std::vector<std::string> authorizations() const;

  // The API's success body for `content`.
  static std::string CompletionJson(const std::string& content, int64_t prompt_tokens, int64_t completion_tokens);
  static std::string ErrorJson(const std::string& message, const std::string& type);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int port_ = 0;
  std::atomic<int> count_{0};
  mutable std::mutex mu_;
  std::vector<nlohmann::json> bodies_;
  std::vector<std::string> auth_;
  Behaviour behaviour_;
  std::thread thread_;
};

}  // namespace navidrive::navi::testing
