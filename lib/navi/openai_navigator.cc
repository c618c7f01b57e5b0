// --backend openai: each clip's rendered prompt and six camera images to an OpenAI-compatible
// chat completions server (navi/openai.h), --samples replies per clip from --concurrency worker
// threads, every reply stored in the reply cache (navi/cache.h) as it arrives so reruns resume.
#include <time.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <thread>

#include <CLI/CLI.hpp>
#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "navi/cache.h"
#include "navi/internal/navigators.h"
#include "navi/prompt.h"
#include "util/hash.h"
#include "util/logging.h"
#include "util/progress.h"
#include "util/redact.h"

namespace navidrive::navi::internal {
namespace {

double ThreadCpuSeconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

std::string JoinPath(const std::string& root, const std::string& rel) {
  if (root.empty() || (!rel.empty() && rel[0] == '/')) return rel;
  return root + "/" + rel;
}

// What the requests of one clip share: its prompt, its images (hashed up front for the cache
// keys, encoded on first need and freed when its last sample is done) and the per-sample keys.
struct ClipWork {
  Status prep = Status::Ok();
  RenderedPrompt prompt;
  std::vector<std::string> image_files;   // absolute / dataroot-joined, prompt order
  std::vector<std::string> image_hashes;  // of the source files
  std::vector<std::string> keys;          // per sample
  std::mutex mu;                          // guards the encoded images
  bool encoded = false;
  Status encode_status = Status::Ok();
  std::vector<std::string> data_uris;
  std::atomic<int> remaining{0};
};

struct SampleResult {
  bool ok = false;
  ChatReply reply;
  std::string error;
};

// What one worker thread counted; added to the run's totals when the thread ends.
struct WorkerCounts {
  CallStats calls;
  int64_t cache_hits = 0;
  int64_t images_encoded = 0;
  double encode_cpu_s = 0;
  double client_cpu_s = 0;

  void Add(const WorkerCounts& w) {
    cache_hits += w.cache_hits;
    images_encoded += w.images_encoded;
    encode_cpu_s += w.encode_cpu_s;
    client_cpu_s += w.client_cpu_s;
    calls.attempts += w.calls.attempts;
    calls.retries += w.calls.retries;
    calls.http_429 += w.calls.http_429;
    calls.http_5xx += w.calls.http_5xx;
    calls.transport_errors += w.calls.transport_errors;
    calls.latencies_s.insert(calls.latencies_s.end(), w.calls.latencies_s.begin(), w.calls.latencies_s.end());
  }
};

// A worker thread's own client (a curl handle keeps its connection) and counts.
struct Worker {
  std::unique_ptr<ChatClient> client;
  Status client_status = Status::Ok();
  WorkerCounts counts;
};

std::vector<ContentPart> UserParts(const ClipWork& w) {
  std::vector<ContentPart> parts;
  parts.push_back({false, w.prompt.user_before_images});
  for (size_t i = 0; i < w.data_uris.size(); ++i) {
    parts.push_back({false, w.prompt.camera_names[i] + ":"});
    parts.push_back({true, w.data_uris[i]});
  }
  parts.push_back({false, w.prompt.user_after_images});
  return parts;
}

class OpenAiNavigator final : public Navigator {
 public:
  OpenAiNavigator(const NaviGenOptions& o, PromptTemplates templates, const std::string& cache_dir)
      : o_(o), templates_(std::move(templates)), cache_(cache_dir), url_(ChatCompletionsUrl(o.endpoint)) {}

  // The API key, or why there is none (then only cached replies can be used).
  void SetApiKey(std::string key, std::string key_error) {
    api_key_ = std::move(key);
    key_error_ = std::move(key_error);
  }

  Result<std::vector<NaviRow>> Generate(const std::vector<ClipInput>& clips, NaviGenStats* stats) override;

  void AddParams(nlohmann::json* params) const override {
    nlohmann::json& p = *params;
    p["model"] = o_.model;
    p["temperature"] = o_.sampling.temperature;
    p["top_p"] = o_.sampling.top_p;
    p["max_tokens"] = o_.sampling.max_tokens;
    p["seed"] = o_.sampling.seed;
    p["samples"] = o_.samples;
    p["image_max_side"] = o_.image.max_side;
    p["jpeg_quality"] = o_.image.jpeg_quality;
    p["image_encoder"] = ImageEncoderId();
    p["prompt_hash"] = templates_.Hash();
  }

 private:
  Status PrepareClip(const ClipInput& clip, ClipWork* w) const;
  std::string CacheKey(const ClipWork& w, int sample) const;
  void RunWorker();
  SampleResult RunSample(ClipWork& w, int sample, Worker* worker);
  Result<std::string> RequestBody(ClipWork& w, int sample, WorkerCounts* counts) const;
  void WaitWithProgress(std::chrono::steady_clock::time_point t0);
  std::vector<NaviRow> CollectRows() const;
  void FillStats(double elapsed_s, NaviGenStats* stats) const;

  const NaviGenOptions o_;
  const PromptTemplates templates_;
  const ReplyCache cache_;
  const std::string url_;
  std::string api_key_, key_error_;

  // One run's work, results and shared counters.
  std::vector<std::unique_ptr<ClipWork>> work_;
  std::vector<std::vector<SampleResult>> results_;
  int64_t total_ = 0;
  std::atomic<int64_t> next_{0};
  std::mutex totals_mu_;
  WorkerCounts totals_;
  std::atomic<int64_t> done_{0};
  std::atomic<int64_t> prompt_tokens_{0};
  std::atomic<int64_t> completion_tokens_{0};
  std::atomic<int64_t> requests_completed_{0};  // replies from the server (not the cache)
  Throttle throttle_;
  std::mutex done_mu_;
  std::condition_variable done_cv_;
};

std::string OpenAiNavigator::CacheKey(const ClipWork& w, int sample) const {
  nlohmann::json k = {
      {"model", o_.model},
      {"system", w.prompt.system},
      {"user_before_images", w.prompt.user_before_images},
      {"user_after_images", w.prompt.user_after_images},
      {"cameras", w.prompt.camera_names},
      {"image_hashes", w.image_hashes},
      {"image_encoding", {{"max_side", o_.image.max_side}, {"jpeg_quality", o_.image.jpeg_quality},
                          {"encoder", ImageEncoderId()}}},
      {"sampling", {{"temperature", o_.sampling.temperature}, {"top_p", o_.sampling.top_p},
                    {"max_tokens", o_.sampling.max_tokens}, {"seed", o_.sampling.seed}}},
      {"sample_index", sample},
  };
  return HashBytes(k.dump());
}

// The prompt and image hashes (cheap), so every cache key is known before any request. A clip's
// missing image lands in w->prep; a template problem is the same for every row and is returned.
Status OpenAiNavigator::PrepareClip(const ClipInput& clip, ClipWork* w) const {
  w->remaining = o_.samples;
  NAVI_ASSIGN_OR_RETURN(w->prompt, RenderPrompt(templates_, clip));
  for (size_t i = 0; i < w->prompt.image_paths.size(); ++i) {
    if (w->prompt.image_paths[i].empty()) {
      w->prep = Status::NotFound("no {} image in the clips shard", w->prompt.camera_names[i]);
      return Status::Ok();
    }
    const std::string file = JoinPath(o_.dataroot, w->prompt.image_paths[i]);
    auto h = HashFile(file);
    if (!h.ok()) {
      w->prep = Status::NotFound("{} image {}: {}", w->prompt.camera_names[i], file, h.status().message());
      return Status::Ok();
    }
    w->image_files.push_back(file);
    w->image_hashes.push_back(std::move(h).value());
  }
  for (int s = 0; s < o_.samples; ++s) w->keys.push_back(CacheKey(*w, s));
  return Status::Ok();
}

// Encodes the clip's images on first need and builds the request; the caller holds w.mu.
Result<std::string> OpenAiNavigator::RequestBody(ClipWork& w, int sample, WorkerCounts* counts) const {
  if (!w.encoded) {
    w.encoded = true;
    const double t0 = ThreadCpuSeconds();
    for (size_t i = 0; i < w.image_files.size(); ++i) {
      auto img = EncodeImageFile(w.image_files[i], o_.image);
      if (!img.ok()) {
        w.encode_status =
            Status(img.status().code(), fmt::format("{}: {}", w.prompt.camera_names[i], img.status().message()));
        w.data_uris.clear();
        break;
      }
      w.data_uris.push_back(JpegDataUri(img->jpeg));
      ++counts->images_encoded;
    }
    counts->encode_cpu_s += ThreadCpuSeconds() - t0;
  }
  if (!w.encode_status.ok()) return w.encode_status;
  SamplingParams sampling = o_.sampling;
  if (sampling.seed >= 0) sampling.seed += sample;
  return BuildChatRequestJson(o_.model, w.prompt.system, UserParts(w), sampling);
}

// One reply: from the cache, else from the server (and then into the cache).
SampleResult OpenAiNavigator::RunSample(ClipWork& w, int sample, Worker* worker) {
  if (!w.prep.ok()) return {false, {}, w.prep.message()};
  if (auto hit = cache_.Get(w.keys[sample])) {
    ++worker->counts.cache_hits;
    return {true, std::move(*hit), ""};
  }
  if (!key_error_.empty()) return {false, {}, key_error_};
  std::string body;
  {
    std::lock_guard<std::mutex> lock(w.mu);
    auto built = RequestBody(w, sample, &worker->counts);
    if (!built.ok()) return {false, {}, built.status().message()};
    body = std::move(built).value();
  }
  if (!worker->client) {
    auto client = ChatClient::Create(url_, api_key_, o_.retry, &throttle_);
    if (client.ok()) {
      worker->client = std::move(client).value();
    } else {
      worker->client_status = client.status();
    }
  }
  if (!worker->client) return {false, {}, worker->client_status.message()};
  auto reply = worker->client->Complete(body, &worker->counts.calls);
  if (!reply.ok()) return {false, {}, reply.status().message()};
  requests_completed_.fetch_add(1);
  Status put = cache_.Put(w.keys[sample], *reply, o_.model);
  if (!put.ok()) log::Warn("cache: {}", put.message());
  return {true, std::move(reply).value(), ""};
}

void OpenAiNavigator::RunWorker() {
  const double cpu0 = ThreadCpuSeconds();
  Worker worker;
  for (int64_t j; (j = next_.fetch_add(1)) < total_;) {
    const size_t c = static_cast<size_t>(j / o_.samples);
    const int s = static_cast<int>(j % o_.samples);
    ClipWork& w = *work_[c];
    SampleResult& out = results_[c][s];
    out = RunSample(w, s, &worker);
    if (out.ok) {
      prompt_tokens_.fetch_add(out.reply.prompt_tokens);
      completion_tokens_.fetch_add(out.reply.completion_tokens);
    }
    if (w.remaining.fetch_sub(1) == 1) {
      std::lock_guard<std::mutex> lock(w.mu);
      std::vector<std::string>().swap(w.data_uris);  // free the clip's images once all its samples are done
    }
    done_.fetch_add(1);
    done_cv_.notify_one();
  }
  worker.counts.client_cpu_s = ThreadCpuSeconds() - cpu0 - worker.counts.encode_cpu_s;
  std::lock_guard<std::mutex> lock(totals_mu_);
  totals_.Add(worker.counts);
}

// Shows progress (a bar on a TTY, a rate line every --progress-interval-s) until every sample is done.
void OpenAiNavigator::WaitWithProgress(std::chrono::steady_clock::time_point t0) {
  Progress progress("requests", total_, "requests");
  int64_t shown = 0;
  auto last_log = t0;
  while (true) {
    std::unique_lock<std::mutex> lock(done_mu_);
    done_cv_.wait_for(lock, std::chrono::milliseconds(200), [&] { return done_.load() != shown; });
    lock.unlock();
    const int64_t d = done_.load();
    if (d > shown) {
      progress.Add(d - shown);
      shown = d;
    }
    const auto now = std::chrono::steady_clock::now();
    const double elapsed = std::chrono::duration<double>(now - t0).count();
    if (std::chrono::duration<double>(now - last_log).count() >= o_.progress_interval_s && d < total_) {
      last_log = now;
      const double rate = elapsed > 0 ? d / elapsed : 0;
      log::Info("requests {}/{}: {} req/s, {} tok/s (completion {} tok/s), ETA {}", d, total_,
                HumanCount(requests_completed_.load() / elapsed),
                HumanCount((prompt_tokens_.load() + completion_tokens_.load()) / elapsed),
                HumanCount(completion_tokens_.load() / elapsed), rate > 0 ? HumanDuration((total_ - d) / rate) : "?");
    }
    if (d >= total_) break;
  }
  progress.Finish();
}

// Every sample's reply in `samples`; the first successful one is the row's text.
std::vector<NaviRow> OpenAiNavigator::CollectRows() const {
  std::vector<NaviRow> rows(results_.size());
  for (size_t c = 0; c < results_.size(); ++c) {
    NaviRow& r = rows[c];
    const SampleResult* first_ok = nullptr;
    for (int s = 0; s < o_.samples; ++s) {
      const SampleResult& sr = results_[c][s];
      if (sr.ok) {
        r.samples.emplace_back(sr.reply.content);
        r.prompt_tokens += sr.reply.prompt_tokens;
        r.completion_tokens += sr.reply.completion_tokens;
        if (!first_ok) first_ok = &sr;
      } else {
        r.samples.emplace_back(std::nullopt);
        if (o_.samples == 1) {
          r.error = sr.error;
        } else {
          r.error += fmt::format("{}sample {}: {}", r.error.empty() ? "" : "; ", s, sr.error);
        }
      }
    }
    if (first_ok) r.SetReply(first_ok->reply.content);
  }
  return rows;
}

void OpenAiNavigator::FillStats(double elapsed_s, NaviGenStats* stats) const {
  stats->requests_needed = total_;
  stats->cache_hits = totals_.cache_hits;
  stats->http_attempts = totals_.calls.attempts;
  stats->retries = totals_.calls.retries;
  stats->http_429 = totals_.calls.http_429;
  stats->http_5xx = totals_.calls.http_5xx;
  stats->transport_errors = totals_.calls.transport_errors;
  stats->prompt_tokens = prompt_tokens_.load();
  stats->completion_tokens = completion_tokens_.load();
  stats->images_encoded = totals_.images_encoded;
  stats->image_encode_cpu_s = totals_.encode_cpu_s;
  stats->client_cpu_s = totals_.client_cpu_s;
  stats->elapsed_s = elapsed_s;
  stats->latency = SummarizeLatencies(totals_.calls.latencies_s);
}

void LogStats(const NaviGenStats& stats, int64_t sent) {
  const double elapsed = stats.elapsed_s;
  log::Info("openai: {} replies needed, {} from the cache, {} from the server in {} ({:.1f} req/s, {:.0f} tok/s); "
            "{} HTTP attempts, {} retries ({} x 429, {} x 5xx, {} transport errors)",
            stats.requests_needed, stats.cache_hits, sent, HumanDuration(elapsed), elapsed > 0 ? sent / elapsed : 0.0,
            elapsed > 0 ? (stats.prompt_tokens + stats.completion_tokens) / elapsed : 0.0, stats.http_attempts,
            stats.retries, stats.http_429, stats.http_5xx, stats.transport_errors);
  if (stats.latency.n > 0) {
    log::Info("latency over {} replies: p50 {:.3f} s, p90 {:.3f} s, p99 {:.3f} s, max {:.3f} s", stats.latency.n,
              stats.latency.p50_s, stats.latency.p90_s, stats.latency.p99_s, stats.latency.max_s);
  }
  if (stats.http_attempts > 0) {
    log::Info("client CPU {:.2f} ms per HTTP attempt (image encoding excluded); images: {} encoded in {:.2f} s CPU "
              "({:.1f} images/s per core)",
              1e3 * stats.client_cpu_s / stats.http_attempts, stats.images_encoded, stats.image_encode_cpu_s,
              stats.image_encode_cpu_s > 0 ? stats.images_encoded / stats.image_encode_cpu_s : 0.0);
  }
}

Result<std::vector<NaviRow>> OpenAiNavigator::Generate(const std::vector<ClipInput>& clips, NaviGenStats* stats) {
  log::Info("openai backend: {} model {} ({} clips x {} samples, concurrency {}, cache {}, prompts {})", RedactUrl(url_),
            o_.model, clips.size(), o_.samples, o_.concurrency, cache_.enabled() ? cache_.dir() : "off",
            templates_.source);
  work_.clear();
  for (const ClipInput& clip : clips) {
    work_.push_back(std::make_unique<ClipWork>());
    NAVI_RETURN_IF_ERROR(PrepareClip(clip, work_.back().get()));
  }
  results_.assign(clips.size(), std::vector<SampleResult>(o_.samples));
  total_ = static_cast<int64_t>(clips.size()) * o_.samples;
  next_ = 0;

  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::thread> threads;
  const int n_threads = static_cast<int>(std::min<int64_t>(o_.concurrency, std::max<int64_t>(1, total_)));
  for (int i = 0; i < n_threads; ++i) threads.emplace_back([this] { RunWorker(); });
  WaitWithProgress(t0);
  for (auto& t : threads) t.join();
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  FillStats(elapsed, stats);
  LogStats(*stats, requests_completed_.load());
  return CollectRows();
}

// <dir of --out>/navi-cache unless --cache-dir or --no-cache say otherwise; "" is no cache.
std::string CacheDir(const NaviGenOptions& o) {
  if (o.no_cache) return "";
  if (!o.cache_dir.empty()) return o.cache_dir;
  const std::filesystem::path parent = std::filesystem::path(o.out_path).parent_path();
  return ((parent.empty() ? std::filesystem::path(".") : parent) / "navi-cache").string();
}

}  // namespace

Status CheckOpenAiOptions(const NaviGenOptions& o) {
  if (o.model.empty()) {
    return Status::InvalidArgument("--backend openai needs --model (the name the server knows the model by)");
  }
  if (o.endpoint.rfind("http://", 0) != 0 && o.endpoint.rfind("https://", 0) != 0) {
    return Status::InvalidArgument("--endpoint '{}': expected an http:// or https:// URL", RedactUrl(o.endpoint));
  }
  if (o.samples < 1 || o.samples > 64) return Status::InvalidArgument("--samples {}: expected 1..64", o.samples);
  if (o.concurrency < 1 || o.concurrency > 256) {
    return Status::InvalidArgument("--concurrency {}: expected 1..256", o.concurrency);
  }
  NAVI_RETURN_IF_ERROR(o.sampling.Check());
  NAVI_RETURN_IF_ERROR(o.retry.Check());
  return o.image.Check();
}

void AddOpenAiFlags(CLI::App* app, NaviGenOptions* o) {
  app->add_option("--prompts", o->prompts_dir,
                  "Directory with system.txt and user.txt (default: the compiled-in pipelines/prompts)")
      ->check(CLI::ExistingDirectory);
  app->add_option("--endpoint", o->endpoint, "OpenAI-compatible server (base URL or .../chat/completions)")
      ->capture_default_str();
  app->add_option("--model", o->model, "Model name as the server knows it");
  app->add_option("--api-key-env", o->api_key_env, "Environment variable holding the API key (Bearer); none: no auth");
  app->add_option("--temperature", o->sampling.temperature)->capture_default_str();
  app->add_option("--top-p", o->sampling.top_p)->capture_default_str();
  app->add_option("--max-tokens", o->sampling.max_tokens)->capture_default_str();
  app->add_option("--seed", o->sampling.seed, "Sampling seed (sample k uses seed + k); -1: none sent")
      ->capture_default_str();
  app->add_option("--samples", o->samples, "Replies per clip")->capture_default_str();
  app->add_option("--concurrency", o->concurrency, "Requests in flight")->capture_default_str();
  app->add_option("--max-retries", o->retry.max_retries, "Retries on 429 / 408 / 5xx / timeouts / dropped connections")
      ->capture_default_str();
  app->add_option("--backoff-base-s", o->retry.backoff_base_s, "First retry delay (doubles each retry, with jitter)")
      ->capture_default_str();
  app->add_option("--backoff-max-s", o->retry.backoff_max_s,
                  "Longest wait before a retry, a server's Retry-After included")
      ->capture_default_str();
  app->add_option("--timeout-s", o->retry.request_timeout_s, "Per-request timeout")->capture_default_str();
  app->add_option("--connect-timeout-s", o->retry.connect_timeout_s)->capture_default_str();
  app->add_option("--max-reply-bytes", o->retry.max_reply_bytes,
                  "Fail a request whose reply is longer than this (a server gone wrong)")
      ->capture_default_str();
  app->add_option("--cache-dir", o->cache_dir, "Reply cache (default: navi-cache next to --out)");
  app->add_flag("--no-cache", o->no_cache, "Neither read nor write the reply cache");
  app->add_option("--image-max-side", o->image.max_side, "Resize so the longest image side is at most this")
      ->capture_default_str();
  app->add_option("--jpeg-quality", o->image.jpeg_quality, "JPEG quality of the re-encoded images")
      ->capture_default_str();
  app->add_option("--max-image-bytes", o->image.max_file_bytes, "Refuse image files larger than this")
      ->capture_default_str();
  app->add_option("--progress-interval-s", o->progress_interval_s, "Seconds between rate log lines")
      ->capture_default_str();
}

Result<std::unique_ptr<Navigator>> CreateOpenAiNavigator(const NaviGenOptions& o) {
  NAVI_ASSIGN_OR_RETURN(PromptTemplates templates, PromptTemplates::Load(o.prompts_dir));
  auto navigator = std::make_unique<OpenAiNavigator>(o, std::move(templates), CacheDir(o));
  if (!o.api_key_env.empty()) {
    const char* v = std::getenv(o.api_key_env.c_str());
    if (v && *v) {
      navigator->SetApiKey(v, "");
    } else {
      std::string why = fmt::format("API key environment variable {} is not set (--api-key-env)", o.api_key_env);
      log::Error("{}: only cached replies can be used", why);
      navigator->SetApiKey("", std::move(why));
    }
  }
  return std::unique_ptr<Navigator>(std::move(navigator));
}

}  // namespace navidrive::navi::internal
