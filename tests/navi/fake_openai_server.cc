#include "fake_openai_server.h"

#include <httplib.h>

#include <chrono>

namespace navidrive::navi::testing {

struct FakeOpenAiServer::Impl {
  httplib::Server server;
};

std::string FakeOpenAiServer::CompletionJson(const std::string& content, int64_t prompt_tokens,
                                             int64_t completion_tokens) {
  const nlohmann::json j = {
      {"id", "chatcmpl-fake"},
      {"object", "chat.completion"},
      {"created", 1700000000},
      {"model", "fake-vlm"},
      {"choices",
       {{{"index", 0}, {"message", {{"role", "assistant"}, {"content", content}}}, {"finish_reason", "stop"}}}},
      {"usage",
       {{"prompt_tokens", prompt_tokens},
        {"completion_tokens", completion_tokens},
        {"total_tokens", prompt_tokens + completion_tokens}}}};
  return j.dump();
}

std::string FakeOpenAiServer::ErrorJson(const std::string& message, const std::string& type) {
  return nlohmann::json{{"error", {{"message", message}, {"type", type}, {"param", nullptr}, {"code", nullptr}}}}.dump();
}

FakeOpenAiServer::FakeOpenAiServer(Behaviour behaviour, int threads)
    : impl_(std::make_unique<Impl>()), behaviour_(std::move(behaviour)) {
  auto& server = impl_->server;
  server.new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
  // As real servers do; without it Nagle + delayed ACK add 40 ms to every reply.
  server.set_tcp_nodelay(true);
  server.Post("/v1/chat/completions", [this](const httplib::Request& req, httplib::Response& res) {
    const int index = count_.fetch_add(1);
    nlohmann::json body = nlohmann::json::parse(req.body, nullptr, false);
    if (body.is_discarded()) body = nullptr;
    {
      std::lock_guard<std::mutex> lock(mu_);
      bodies_.push_back(body);
      auth_.push_back(req.get_header_value("Authorization"));
    }
    const FakeReply r = behaviour_(index, body);
    if (r.delay_s > 0) std::this_thread::sleep_for(std::chrono::duration<double>(r.delay_s));
    if (r.retry_after_s >= 0) res.set_header("Retry-After", std::to_string(static_cast<int>(r.retry_after_s)));
    if (!r.retry_after.empty()) res.set_header("Retry-After", r.retry_after);
    res.status = r.status;
    std::string out;
    if (!r.raw_body.empty()) {
      out = r.raw_body;
    } else if (r.status == 200) {
      out = CompletionJson(r.content, r.prompt_tokens, r.completion_tokens);
    } else {
      out = ErrorJson(r.status == 429 ? "Rate limit reached, slow down" : "The server had an error", 
                      r.status == 429 ? "rate_limit_error" : r.status >= 500 ? "server_error" : "invalid_request_error");
    }
    if (r.drop_connection) {
      // Promise the full length, send half, then fail the provider: httplib closes the socket.
      const size_t half = out.size() / 2;
      res.set_content_provider(out.size(), "application/json",
                               [out, half](size_t offset, size_t, httplib::DataSink& sink) {
                                 if (offset == 0) {
                                   sink.write(out.data(), half);
                                   return true;
                                 }
                                 return false;
                               });
      return;
    }
    res.set_content(out, "application/json");
  });
  port_ = server.bind_to_any_port("127.0.0.1");
  thread_ = std::thread([this] { impl_->server.listen_after_bind(); });
  for (int i = 0; i < 1000 && !server.is_running(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(2));
}

FakeOpenAiServer::~FakeOpenAiServer() {
  impl_->server.stop();
  if (thread_.joinable()) thread_.join();
}

std::string FakeOpenAiServer::endpoint() const { return "http://127.0.0.1:" + std::to_string(port_) + "/v1"; }

std::vector<nlohmann::json> FakeOpenAiServer::bodies() const {
  std::lock_guard<std::mutex> lock(mu_);
  return bodies_;
}

std::vector<std::string> FakeOpenAiServer::authorizations() const {
  std::lock_guard<std::mutex> lock(mu_);
  return auth_;
}

}  // namespace navidrive::navi::testing
