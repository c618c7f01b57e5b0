// --backend openai against FakeOpenAiServer (a protocol test double in this process): request
// shape, usage accounting, retries on 429 / 5xx / dropped connections / timeouts, the reply cache
// (resume and free re-runs, also of a SIGKILLed navi-gen process), per-clip errors in the error
// column, Retry-After in both forms, and bounded concurrency.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include <fmt/core.h>

#include "fake_openai_server.h"
#include "navi/generate.h"
#include "navi/openai.h"
#include "shard/reader.h"
#include "test_clips.h"
#include "util/file.h"
#include "util/logging.h"

namespace navidrive::navi {
namespace {

using testing::FakeOpenAiServer;
using testing::FakeReply;
using testing::ReadColumn;

std::vector<int64_t> ReadInt64(const std::string& path, const std::string& name) {
  std::vector<int64_t> out;
  auto reader = std::move(shard::ShardReader::Open(path)).value();
  const int col = *reader->ColumnIndex(name);
  for (int b = 0; b < reader->num_batches(); ++b) {
    auto batch = reader->ReadBatch(b);
    auto v = *shard::AsNumeric<int64_t>(batch->column(col));
    for (int64_t i = 0; i < batch->num_rows; ++i) out.push_back(v[i]);
  }
  return out;
}

// Which RunDir clip a request is for: tok k drives at 2 + 0.5 k m/s, and the prompt says so.
int ClipOf(const nlohmann::json& req) {
  if (!req.is_object()) return -1;
  const std::string user = req["messages"][1]["content"].dump();
  for (int k = 0; k < 100; ++k) {
    const std::string x = fmt::format("speed: {:.2f} m/s", 2.0 + 0.5 * k);
    if (user.find(x) != std::string::npos) return k;
  }
  return -1;
}

// A run directory: n clips with 6 small images each, and options pointing at `endpoint`.
struct RunDir {
  std::string dir;
  std::vector<ClipInput> clips;
  NaviGenOptions o;
  RunDir(const std::string& name, int n, const std::string& endpoint, int image_width = 320) {
    dir = testing::TempDir(name);
    for (int i = 0; i < n; ++i) {
      ClipInput c = testing::StraightClip("tok" + std::to_string(i), 2.0 + 0.5 * i);
      clips.push_back(c);
    }
    testing::WriteClips(dir + "/clips.arrow", clips);
    testing::WriteImages(dir + "/dataroot", clips, image_width, image_width * 9 / 16);
    o.clips_path = dir + "/clips.arrow";
    o.out_path = dir + "/reasons.arrow";
    o.backend = Backend::kOpenAi;
    o.dataroot = dir + "/dataroot";
    o.endpoint = endpoint;
    o.model = "fake-vlm";
    o.cache_dir = dir + "/cache";
    o.retry.backoff_base_s = 0.01;
    o.retry.backoff_max_s = 0.05;
    o.retry.max_retries = 3;
    o.retry.request_timeout_s = 5;
    o.image.max_side = 128;
    o.concurrency = 4;
    o.progress_interval_s = 1e9;
  }
  ~RunDir() { std::filesystem::remove_all(dir); }
};

TEST(OpenAi, RequestShapeUsageAndCacheMakesRerunsFree) {
  FakeOpenAiServer server([](int, const nlohmann::json&) { return FakeReply{}; });
  RunDir run("shape", 3, server.endpoint());
  run.o.sampling.seed = 7;
  run.o.sampling.max_tokens = 300;
  run.o.samples = 2;
  NaviGenStats stats;
  ASSERT_TRUE(RunNaviGen(run.o, &stats).ok());
  EXPECT_EQ(server.requests(), 6);  // 3 clips x 2 samples
  EXPECT_EQ(stats.cache_hits, 0);
  EXPECT_EQ(stats.prompt_tokens, 6 * 1200);
  EXPECT_EQ(stats.completion_tokens, 6 * 80);
  EXPECT_EQ(stats.latency.n, 6);

  const nlohmann::json body = server.bodies()[0];
  EXPECT_EQ(body["model"], "fake-vlm");
  EXPECT_EQ(body["max_tokens"], 300);
  EXPECT_TRUE(body["seed"] == 7 || body["seed"] == 8);
  ASSERT_EQ(body["messages"].size(), 2u);
  EXPECT_EQ(body["messages"][0]["role"], "system");
  const auto& parts = body["messages"][1]["content"];
  std::vector<std::string> labels;
  int images = 0;
  for (const auto& p : parts) {
    if (p["type"] == "image_url") {
      ++images;
      EXPECT_EQ(p["image_url"]["url"].get<std::string>().rfind("data:image/jpeg;base64,/9j/", 0), 0u);
    } else if (p["text"].get<std::string>().rfind("CAM_", 0) == 0) {
      labels.push_back(p["text"]);
    }
  }
  EXPECT_EQ(images, 6);
  const std::vector<std::string> want = {"CAM_FRONT_LEFT:", "CAM_FRONT:", "CAM_FRONT_RIGHT:",
                                         "CAM_BACK_RIGHT:", "CAM_BACK:",  "CAM_BACK_LEFT:"};
  EXPECT_EQ(labels, want);
  EXPECT_EQ(server.authorizations()[0], "");  // no --api-key-env: no header

  EXPECT_EQ(*ReadColumn(run.o.out_path, "action")[1], "Keep straight.");
  EXPECT_FALSE(ReadColumn(run.o.out_path, "error")[1].has_value());
  EXPECT_EQ(ReadInt64(run.o.out_path, "completion_tokens")[2], 160);
  const std::string first = *ReadFileToString(run.o.out_path);

  // Re-run: everything from the cache, not one request, the same bytes.
  NaviGenStats again;
  ASSERT_TRUE(RunNaviGen(run.o, &again).ok());
  EXPECT_EQ(server.requests(), 6);
  EXPECT_EQ(again.cache_hits, 6);
  EXPECT_EQ(*ReadFileToString(run.o.out_path), first);

  // Another sampling parameter is another key.
  run.o.sampling.temperature = 0.7;
  ASSERT_TRUE(RunNaviGen(run.o).ok());
  EXPECT_EQ(server.requests(), 12);
}

TEST(OpenAi, RetriesOn429WithRetryAfterAnd5xxAndDroppedConnections) {
  // Request 0: 429 Retry-After 1; 1: 503; 2: dropped connection; then OK.
  FakeOpenAiServer server([](int i, const nlohmann::json&) {
    FakeReply r;
    if (i == 0) r.status = 429, r.retry_after_s = 1;
    if (i == 1) r.status = 503;
    if (i == 2) r.drop_connection = true;
    return r;
  });
  RunDir run("retry", 1, server.endpoint());
  run.o.concurrency = 1;
  run.o.retry.backoff_max_s = 2;  // the cap of any wait: above the Retry-After asked for
  NaviGenStats stats;
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(RunNaviGen(run.o, &stats).ok());
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(server.requests(), 4);
  EXPECT_EQ(stats.http_attempts, 4);
  EXPECT_EQ(stats.retries, 3);
  EXPECT_EQ(stats.http_429, 1);
  EXPECT_EQ(stats.http_5xx, 1);
  EXPECT_EQ(stats.transport_errors, 1);
  EXPECT_GE(elapsed, 1.0);  // Retry-After honoured, not the 10 ms backoff
  EXPECT_FALSE(ReadColumn(run.o.out_path, "error")[0].has_value());
}

// Expected epoch seconds computed by hand: days since 1970-01-01 (365 a year plus one per leap
// year passed, plus the days of the months before), times 86400, plus the time of day.
TEST(OpenAi, ImfFixdateByHand) {
  // 2015-10-21: 45 years (11 of them leap: 1972..2012) = 16436 days; Jan..Sep of 2015 = 273 days,
  // + 20 = 16729 days = 1445385600 s; 07:28:00 = 26880 s.
  EXPECT_EQ(ParseImfFixdate("Wed, 21 Oct 2015 07:28:00 GMT"), int64_t{1445412480});
  // RFC 9110's example. 1994-11-06: 24 years (6 leap) = 8766 days; Jan..Oct = 304, + 5 = 9075 days
  // = 784080000 s; 08:49:37 = 31777 s.
  EXPECT_EQ(ParseImfFixdate("Sun, 06 Nov 1994 08:49:37 GMT"), int64_t{784111777});
  // 2024-02-29 (a leap day): 54 years (13 leap: 1972..2020) = 19723 days; + 31 + 28 = 19782 days.
  EXPECT_EQ(ParseImfFixdate("Thu, 29 Feb 2024 00:00:00 GMT"), int64_t{19782} * 86400);
  // 2000 is a leap year (divisible by 400): 30 years, 7 leap (1972..1996) = 10957 days.
  EXPECT_EQ(ParseImfFixdate("Sat, 01 Jan 2000 00:00:00 GMT"), int64_t{10957} * 86400);
  EXPECT_EQ(ParseImfFixdate("Tue, 29 Feb 2000 23:59:59 GMT"), int64_t{10957 + 31 + 28} * 86400 + 86399);
  EXPECT_EQ(ParseImfFixdate("Thu, 01 Jan 1970 00:00:00 GMT"), int64_t{0});

  EXPECT_EQ(ParseImfFixdate("Wed, 29 Feb 2023 00:00:00 GMT"), std::nullopt);  // 2023 is not a leap year
  EXPECT_EQ(ParseImfFixdate("Mon, 01 Mar 1900 00:00:00 GMT").has_value(), true);
  EXPECT_EQ(ParseImfFixdate("Thu, 29 Feb 1900 00:00:00 GMT"), std::nullopt);  // 1900: divisible by 100, not 400
  EXPECT_EQ(ParseImfFixdate("Wed, 31 Apr 2015 07:28:00 GMT"), std::nullopt);
  EXPECT_EQ(ParseImfFixdate("Wed, 00 Oct 2015 07:28:00 GMT"), std::nullopt);
  EXPECT_EQ(ParseImfFixdate("Wed, 21 Oct 2015 24:00:00 GMT"), std::nullopt);
  EXPECT_EQ(ParseImfFixdate("Wed, 21 Oct 2015 07:60:00 GMT"), std::nullopt);
  EXPECT_EQ(ParseImfFixdate("Wed, 21 Oct 2015 07:28:00 UTC"), std::nullopt);
  EXPECT_EQ(ParseImfFixdate("Wed, 21 oct 2015 07:28:00 GMT"), std::nullopt);  // names are case-sensitive
  EXPECT_EQ(ParseImfFixdate("Wed, 21 Okt 2015 07:28:00 GMT"), std::nullopt);
  EXPECT_EQ(ParseImfFixdate("Wen, 21 Oct 2015 07:28:00 GMT"), std::nullopt);
  EXPECT_EQ(ParseImfFixdate("Wed, 21 Oct 15 07:28:00 GMT"), std::nullopt);
  EXPECT_EQ(ParseImfFixdate("Wed, 1 Oct 2015 07:28:00 GMT"), std::nullopt);
  EXPECT_EQ(ParseImfFixdate("Wed 21 Oct 2015 07:28:00 GMT"), std::nullopt);
  EXPECT_EQ(ParseImfFixdate("Wednesday, 21-Oct-15 07:28:00 GMT"), std::nullopt);  // obsolete RFC 850 form
  EXPECT_EQ(ParseImfFixdate("Wed, 2x Oct 2015 07:28:00 GMT"), std::nullopt);
  EXPECT_EQ(ParseImfFixdate(""), std::nullopt);
}

TEST(OpenAi, RetryAfterDelaySecondsOrHttpDate) {
  const auto at = [](int64_t epoch_s) { return std::chrono::system_clock::time_point(std::chrono::seconds(epoch_s)); };
  const auto now = at(1445412480 - 30);  // 30 s before Wed, 21 Oct 2015 07:28:00 GMT
  auto ra = [&](std::string_view v, std::chrono::system_clock::time_point t) -> double {
    auto r = ParseRetryAfter(v, t);
    EXPECT_TRUE(r.ok()) << v << ": " << r.status().ToString();
    return r.ok() ? *r : -1;
  };
  EXPECT_EQ(ra("120", now), 120.0);
  EXPECT_EQ(ra(" 7\r\n", now), 7.0);  // as the header callback sees the line
  EXPECT_EQ(ra("0", now), 0.0);
  EXPECT_EQ(ra("1.5", now), 1.5);  // not in the grammar, but sent by some servers
  EXPECT_EQ(ra("Wed, 21 Oct 2015 07:28:00 GMT", now), 30.0);
  EXPECT_EQ(ra(" Wed, 21 Oct 2015 07:28:00 GMT\r\n", now), 30.0);
  EXPECT_EQ(ra("Wed, 21 Oct 2015 07:28:00 GMT", now + std::chrono::milliseconds(29500)), 0.5);
  // A date that has passed: no wait (clamped at 0, not negative).
  EXPECT_EQ(ra("Wed, 21 Oct 2015 07:28:00 GMT", at(1445412480 + 3600)), 0.0);
  // 1 day and 1 hour ahead: 90000 s (the client caps it at RetryPolicy::backoff_max_s).
  EXPECT_EQ(ra("Thu, 22 Oct 2015 08:28:00 GMT", at(1445412480)), 90000.0);

  for (std::string_view bad : {"", "  ", "-5", "1.", ".5", "1e3", "soon", "12 s", "Wed, 21 Oct 2015 07:28:00", "Wed, 32 Oct 2015 07:28:00 GMT"}) {
    auto r = ParseRetryAfter(bad, now);
    ASSERT_FALSE(r.ok()) << "'" << bad << "' parsed as " << *r;
    EXPECT_NE(r.status().message().find("neither delay-seconds nor an HTTP-date"), std::string::npos) << r.status().message();
  }
}

// An HTTP-date Retry-After through the client: one in the past retries at once, one a day ahead is
// capped by backoff_max_s (without the cap this test would wait a day), junk falls back to the
// backoff. Each 429 is followed by a success.
TEST(OpenAi, RetryAfterHttpDateIsHonouredAndCapped) {
  const auto http_date = [](std::chrono::system_clock::time_point t) {
    const std::time_t tt = std::chrono::system_clock::to_time_t(t);
    std::tm tm{};
    gmtime_r(&tt, &tm);
    char buf[64];
    std::strftime(buf, sizeof buf, "%a, %d %b %Y %H:%M:%S GMT", &tm);
    return std::string(buf);
  };
  const auto now = std::chrono::system_clock::now();
  const std::vector<std::string> headers = {http_date(now - std::chrono::hours(1)), http_date(now + std::chrono::hours(24)),
                                            "whenever"};
  FakeOpenAiServer server([&](int i, const nlohmann::json&) {
    FakeReply r;
    if (i % 2 == 0) r.status = 429, r.retry_after = headers[static_cast<size_t>(i / 2) % headers.size()];
    return r;
  });
  RunDir run("retry_date", 3, server.endpoint());
  run.o.concurrency = 1;
  run.o.retry.backoff_max_s = 0.2;
  NaviGenStats stats;
  ASSERT_TRUE(RunNaviGen(run.o, &stats).ok());
  EXPECT_EQ(server.requests(), 6);
  EXPECT_EQ(stats.http_429, 3);
  EXPECT_EQ(stats.retries, 3);
  for (const auto& e : ReadColumn(run.o.out_path, "error")) EXPECT_FALSE(e.has_value()) << *e;
}

TEST(OpenAi, FailuresLandInTheErrorColumnAndResumeFromCache) {
  // tok0: 400 (not retried); tok1: always 500; tok2: malformed JSON; tok3: no sections;
  // tok4: slower than the timeout; tok5: fine.
  std::atomic<bool> healthy{false};
  FakeOpenAiServer server([&](int, const nlohmann::json& req) {
    FakeReply r;
    if (healthy) return r;
    switch (ClipOf(req)) {
      case 0: r.status = 400; break;
      case 1: r.status = 500; break;
      case 2: r.raw_body = "{\"choices\": [ {\"message\": "; break;
      case 3: r.content = "The road is clear, go on."; break;
      case 4: r.delay_s = 1.5; break;
      default: break;
    }
    return r;
  });
  RunDir run("errors", 6, server.endpoint());
  run.o.retry.max_retries = 2;
  run.o.retry.request_timeout_s = 0.5;
  NaviGenStats stats;
  ASSERT_TRUE(RunNaviGen(run.o, &stats).ok());  // some rows have text: the shard is written
  const auto errors = ReadColumn(run.o.out_path, "error");
  const auto text = ReadColumn(run.o.out_path, "text");
  ASSERT_EQ(errors.size(), 6u);
  EXPECT_NE(errors[0]->find("HTTP 400: The server had an error"), std::string::npos) << *errors[0];
  EXPECT_NE(errors[1]->find("giving up after 3 attempts; last error: HTTP 500"), std::string::npos) << *errors[1];
  EXPECT_NE(errors[2]->find("malformed JSON reply"), std::string::npos) << *errors[2];
  EXPECT_EQ(*errors[3], "reply lacks section(s): Perception, Action, Reasoning");
  EXPECT_EQ(*text[3], "The road is clear, go on.");  // the reply is kept
  EXPECT_NE(errors[4]->find("Timeout"), std::string::npos) << *errors[4];
  EXPECT_FALSE(errors[5].has_value());
  EXPECT_FALSE(text[0].has_value());
  EXPECT_EQ(stats.rows_with_error, 5);
  // 400 and malformed: 1 attempt each; 500 and timeout: 3 each; tok3 and tok5: 1 each.
  EXPECT_EQ(server.requests(), 10);

  // The server recovers: only the clips without a reply are asked again (tok3's reply is cached
  // as it came; the cache keeps completed replies, whatever their content).
  healthy = true;
  NaviGenStats resumed;
  ASSERT_TRUE(RunNaviGen(run.o, &resumed).ok());
  EXPECT_EQ(resumed.cache_hits, 2);
  EXPECT_EQ(server.requests(), 14);
  const auto errors2 = ReadColumn(run.o.out_path, "error");
  EXPECT_FALSE(errors2[0].has_value());
  EXPECT_TRUE(errors2[3].has_value());
  EXPECT_FALSE(errors2[4].has_value());
}

// A child process with stdout and stderr to `log`; the pid, or -1.
pid_t Spawn(const std::vector<std::string>& argv, const std::string& log) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, args[0], &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

// Completed entries of a reply cache (atomic writes leave dot-named temp files until renamed).
std::vector<std::string> CacheEntries(const std::string& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (auto it = std::filesystem::recursive_directory_iterator(dir, ec);
       !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (it->is_regular_file() && name[0] != '.' && it->path().extension() == ".json") out.push_back(it->path().string());
  }
  return out;
}

// The issue's resume check with a real process: navi-gen --backend openai is SIGKILLed after some
// replies reached the cache and others are still on the wire (the server holds them), then run
// again. The second run completes, asks only for the clips whose reply had not landed, and writes
// the shard an uninterrupted run writes, byte for byte. Which run sent a request is told by its API
// key (not part of the cache key).
TEST(OpenAi, KilledProcessResumesWithoutAskingAgain) {
  const char* bin_dir = std::getenv("NAVIDRIVE_BIN");
  const std::string bin = std::string(bin_dir ? bin_dir : NAVIDRIVE_BINARY_DIR "/bin") + "/navi-gen";
  ASSERT_TRUE(std::filesystem::exists(bin)) << bin;
  constexpr int kClips = 12, kLanded = 5, kConcurrency = 3;
  std::mutex gate_mu;
  std::condition_variable gate_cv;
  bool gate_open = false;
  FakeOpenAiServer server([&](int index, const nlohmann::json& req) {
    FakeReply r;
    const int k = ClipOf(req);
    r.content = fmt::format("Perception: clip {} ahead.\n\nAction: Keep straight.\n\nReasoning: clip {} is clear.", k, k);
    r.delay_s = 0.05;
    if (index >= kLanded) {  // a slow reply: held until the killed run is gone
      std::unique_lock<std::mutex> lock(gate_mu);
      gate_cv.wait_for(lock, std::chrono::seconds(60), [&] { return gate_open; });
    }
    return r;
  });
  RunDir run("resume", kClips, server.endpoint());
  auto navi_gen = [&](const std::string& out, const std::string& cache, const std::string& key) {
    ::setenv("NAVI_RESUME_TEST_KEY", key.c_str(), 1);
    const pid_t pid = Spawn({bin, "--clips", run.o.clips_path, "--out", out, "--backend", "openai", "--dataroot",
                             run.o.dataroot, "--endpoint", server.endpoint(), "--model", "fake-vlm", "--api-key-env",
                             "NAVI_RESUME_TEST_KEY", "--cache-dir", cache, "--concurrency", std::to_string(kConcurrency),
                             "--image-max-side", "128", "--max-retries", "0", "--timeout-s", "120"},
                            run.dir + "/log.txt");
    ::unsetenv("NAVI_RESUME_TEST_KEY");
    return pid;
  };
  const std::string cache = run.dir + "/cache", out = run.dir + "/reasons.arrow";

  // Run 1: killed once kLanded replies are cached; kConcurrency more requests are held by the server.
  const pid_t first = navi_gen(out, cache, "run1");
  ASSERT_GT(first, 0);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  int wstatus = 0;
  bool exited_early = false;
  while (CacheEntries(cache).size() < kLanded && std::chrono::steady_clock::now() < deadline) {
    if (::waitpid(first, &wstatus, WNOHANG) == first) {
      exited_early = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (!exited_early) {
    ::kill(first, SIGKILL);
    ASSERT_EQ(::waitpid(first, &wstatus, 0), first);
  }
  ASSERT_FALSE(exited_early) << *ReadFileToString(run.dir + "/log.txt");
  EXPECT_TRUE(WIFSIGNALED(wstatus) && WTERMSIG(wstatus) == SIGKILL);
  EXPECT_FALSE(std::filesystem::exists(out));  // killed before the shard was written
  const std::vector<std::string> entries = CacheEntries(cache);
  ASSERT_EQ(entries.size(), static_cast<size_t>(kLanded)) << "the server answers only " << kLanded << " requests";
  std::set<int> landed;
  for (const std::string& e : entries) {
    const nlohmann::json j = nlohmann::json::parse(*ReadFileToString(e));
    int k = -1;
    ASSERT_EQ(std::sscanf(j["content"].get<std::string>().c_str(), "Perception: clip %d", &k), 1) << e;
    landed.insert(k);
  }
  ASSERT_EQ(landed.size(), static_cast<size_t>(kLanded));
  {
    std::lock_guard<std::mutex> lock(gate_mu);
    gate_open = true;
  }
  gate_cv.notify_all();

  // Run 2 completes.
  const pid_t second = navi_gen(out, cache, "run2");
  ASSERT_GT(second, 0);
  ASSERT_EQ(::waitpid(second, &wstatus, 0), second);
  ASSERT_TRUE(WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0) << *ReadFileToString(run.dir + "/log.txt");
  const auto text = ReadColumn(out, "text");
  ASSERT_EQ(text.size(), static_cast<size_t>(kClips));
  for (int k = 0; k < kClips; ++k) {
    ASSERT_TRUE(text[k].has_value()) << "row " << k;
    EXPECT_NE(text[k]->find(fmt::format("clip {} ahead", k)), std::string::npos) << *text[k];
  }
  for (const auto& e : ReadColumn(out, "error")) EXPECT_FALSE(e.has_value()) << *e;

  // What each run asked for: run 2 exactly the clips without a cached reply, each once.
  const std::vector<nlohmann::json> bodies = server.bodies();
  const std::vector<std::string> auth = server.authorizations();
  ASSERT_EQ(bodies.size(), auth.size());
  std::map<int, int> asked_by_run2;
  int asked_by_run1 = 0;
  for (size_t i = 0; i < bodies.size(); ++i) {
    if (auth[i] == "Bearer run2") ++asked_by_run2[ClipOf(bodies[i])];
    if (auth[i] == "Bearer run1") ++asked_by_run1;
  }
  EXPECT_GE(asked_by_run1, kLanded);
  EXPECT_LE(asked_by_run1, kLanded + kConcurrency);
  std::map<int, int> want;
  for (int k = 0; k < kClips; ++k) {
    if (!landed.count(k)) want[k] = 1;
  }
  EXPECT_EQ(asked_by_run2, want);

  // An uninterrupted run with its own cache writes the same bytes.
  const std::string out3 = run.dir + "/uninterrupted.arrow";
  const pid_t third = navi_gen(out3, run.dir + "/cache3", "run3");
  ASSERT_GT(third, 0);
  ASSERT_EQ(::waitpid(third, &wstatus, 0), third);
  ASSERT_TRUE(WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0) << *ReadFileToString(run.dir + "/log.txt");
  const auto resumed_bytes = ReadFileToString(out), uninterrupted_bytes = ReadFileToString(out3);
  ASSERT_TRUE(resumed_bytes.ok() && uninterrupted_bytes.ok());
  EXPECT_TRUE(*resumed_bytes == *uninterrupted_bytes) << "resumed and uninterrupted shards differ";
  EXPECT_EQ(server.requests(), static_cast<int>(bodies.size()) + kClips);
}

TEST(OpenAi, ServerDownMissingKeyAndMissingImage) {
  // A port nobody listens on: bind a server, note its port, stop it.
  int dead_port;
  {
    FakeOpenAiServer s([](int, const nlohmann::json&) { return FakeReply{}; });
    dead_port = s.port();
  }
  RunDir down("down", 2, "http://127.0.0.1:" + std::to_string(dead_port) + "/v1");
  down.o.retry.max_retries = 1;
  NaviGenStats stats;
  const Status st = RunNaviGen(down.o, &stats);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("no row got any reasoning"), std::string::npos) << st.message();
  const auto errors = ReadColumn(down.o.out_path, "error");  // written anyway, with every row's error
  ASSERT_EQ(errors.size(), 2u);
  EXPECT_NE(errors[0]->find("Couldn't connect"), std::string::npos) << *errors[0];

  FakeOpenAiServer server([](int, const nlohmann::json&) { return FakeReply{}; });
  RunDir run("key", 2, server.endpoint());
  run.o.api_key_env = "NAVI_TEST_KEY_THAT_IS_NOT_SET";
  ::unsetenv(run.o.api_key_env.c_str());
  EXPECT_FALSE(RunNaviGen(run.o).ok());
  EXPECT_EQ(server.requests(), 0);
  EXPECT_EQ(*ReadColumn(run.o.out_path, "error")[1],
            "API key environment variable NAVI_TEST_KEY_THAT_IS_NOT_SET is not set (--api-key-env)");
  ::setenv(run.o.api_key_env.c_str(), "sk-test", 1);
  std::filesystem::remove(run.dir + "/dataroot/" + run.clips[1].image_paths[3]);  // tok1's CAM_FRONT
  ASSERT_TRUE(RunNaviGen(run.o).ok());
  ::unsetenv(run.o.api_key_env.c_str());
  EXPECT_EQ(server.requests(), 1);
  EXPECT_EQ(server.authorizations()[0], "Bearer sk-test");
  const auto errors2 = ReadColumn(run.o.out_path, "error");
  EXPECT_FALSE(errors2[0].has_value());
  EXPECT_NE(errors2[1]->find("CAM_FRONT image"), std::string::npos) << *errors2[1];
  EXPECT_NE(errors2[1]->find("tok1.jpg"), std::string::npos) << *errors2[1];
}

// A Retry-After far beyond --backoff-max-s waits --backoff-max-s, not a fixed cap of its own.
TEST(OpenAi, RetryAfterIsBoundedByBackoffMax) {
  FakeOpenAiServer server([](int i, const nlohmann::json&) {
    FakeReply r;
    if (i == 0) r.status = 429, r.retry_after_s = 100000;
    return r;
  });
  RunDir run("retry_bound", 1, server.endpoint());
  run.o.concurrency = 1;
  run.o.retry.backoff_max_s = 0.2;
  const auto t0 = std::chrono::steady_clock::now();
  NaviGenStats stats;
  ASSERT_TRUE(RunNaviGen(run.o, &stats).ok());
  const double waited_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(stats.http_429, 1);
  EXPECT_LT(waited_s, 10.0);
}

// A server (or proxy) that echoes the Authorization header: the key must reach neither the shard
// (text and error columns), nor the reply cache, nor the log.
TEST(OpenAi, EchoedApiKeyIsRedactedEverywhere) {
  const std::string key = "sk-echo-7f3a9c1e55";
  FakeOpenAiServer server([&](int, const nlohmann::json& req) {
    FakeReply r;
    if (ClipOf(req) == 0) {
      r.status = 400;
      r.raw_body = FakeOpenAiServer::ErrorJson("bad header Authorization: Bearer " + key, "invalid_request_error");
    } else {
      r.content = "Perception: headers seen: Bearer " + key + ".\n\nAction: Keep straight.\n\nReasoning: echo.";
    }
    return r;
  });
  RunDir run("redact", 2, server.endpoint());
  run.o.api_key_env = "NAVI_TEST_ECHOED_KEY";
  ::setenv(run.o.api_key_env.c_str(), key.c_str(), 1);
  ::testing::internal::CaptureStderr();
  const Status st = RunNaviGen(run.o);
  const std::string log_text = ::testing::internal::GetCapturedStderr();
  ::unsetenv(run.o.api_key_env.c_str());
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(server.authorizations()[0], "Bearer " + key);  // the server did get it
  EXPECT_EQ(log_text.find(key), std::string::npos) << log_text;
  for (const char* column : {"text", "error"}) {
    for (const auto& v : ReadColumn(run.o.out_path, column)) {
      if (!v) continue;
      EXPECT_EQ(v->find(key), std::string::npos) << column << ": " << *v;
    }
  }
  EXPECT_NE(ReadColumn(run.o.out_path, "error")[0]->find("[redacted API key]"), std::string::npos);
  for (const auto& entry : std::filesystem::recursive_directory_iterator(run.o.cache_dir)) {
    if (!entry.is_regular_file()) continue;
    EXPECT_EQ(ReadFileToString(entry.path().string()).value().find(key), std::string::npos) << entry.path();
  }
}

// Credentials in the endpoint URL (user:password@, ?key=): the server gets them, but neither the
// log nor the shard's error column shows them, even when the server echoes them back.
TEST(OpenAi, EndpointCredentialsAreRedactedEverywhere) {
  const std::string password = "sk-url-5ecret9d", query_key = "qk-5ecret8e";
  FakeOpenAiServer server([&](int, const nlohmann::json& req) {
    FakeReply r;
    if (ClipOf(req) == 0) {
      r.status = 400;
      r.raw_body = FakeOpenAiServer::ErrorJson("bad request ?key=" + query_key + " as u:" + password, "invalid_request_error");
    } else {
      r.content = "Perception: clear.\n\nAction: Keep straight.\n\nReasoning: none.";
    }
    return r;
  });
  std::string endpoint = server.endpoint();  // http://127.0.0.1:<port>/v1
  endpoint.insert(endpoint.find("://") + 3, "u:" + password + "@");
  endpoint += "?key=" + query_key;
  RunDir run("url_redact", 2, endpoint);
  ::testing::internal::CaptureStderr();
  const Status st = RunNaviGen(run.o);
  const std::string log_text = ::testing::internal::GetCapturedStderr();
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(server.requests(), 2) << "the query key did not reach the server's route";
  for (const std::string& secret : {password, query_key}) {
    EXPECT_EQ(log_text.find(secret), std::string::npos) << log_text;
    for (const auto& v : ReadColumn(run.o.out_path, "error")) {
      if (!v) continue;
      EXPECT_EQ(v->find(secret), std::string::npos) << *v;
    }
  }
  EXPECT_NE(log_text.find("http://[redacted]@127.0.0.1"), std::string::npos) << log_text;
  EXPECT_NE(ReadColumn(run.o.out_path, "error")[0]->find("[redacted]"), std::string::npos);
  EXPECT_EQ(ChatCompletionsUrl("http://h/v1?key=K#f"), "http://h/v1/chat/completions?key=K#f");
}

// A reply past --max-reply-bytes is not read further: that row fails naming the limit, the others
// are unaffected.
TEST(OpenAi, AnOverlongReplyIsCutOffAndNamed) {
  FakeOpenAiServer server([&](int, const nlohmann::json& req) {
    FakeReply r;
    r.content = ClipOf(req) == 0 ? "Perception: " + std::string(200000, 'x')
                                 : "Perception: clear.\n\nAction: Keep straight.\n\nReasoning: none.";
    return r;
  });
  RunDir run("long_reply", 2, server.endpoint());
  run.o.retry.max_reply_bytes = 64 << 10;
  const Status st = RunNaviGen(run.o);
  ASSERT_TRUE(st.ok()) << st.ToString();
  const auto errors = ReadColumn(run.o.out_path, "error");
  ASSERT_EQ(errors.size(), 2u);
  ASSERT_TRUE(errors[0].has_value());
  EXPECT_NE(errors[0]->find("the reply passed 65536 bytes (--max-reply-bytes)"), std::string::npos) << *errors[0];
  EXPECT_FALSE(errors[1].has_value()) << *errors[1];
}

// Replies without their sections on every row: the run is a failure (exit 1), not "done", though
// the shard keeps each row's text and error for a look.
TEST(OpenAi, NoReplyWithItsSectionsIsAFailedRun) {
  FakeOpenAiServer server([&](int, const nlohmann::json&) {
    FakeReply r;
    r.content = "I cannot see the road.";
    return r;
  });
  RunDir run("no_sections", 2, server.endpoint());
  const Status st = RunNaviGen(run.o);
  EXPECT_EQ(st.code(), StatusCode::kIOError) << st.ToString();
  EXPECT_NE(st.message().find("every row has an error"), std::string::npos) << st.message();
  const auto errors = ReadColumn(run.o.out_path, "error");
  ASSERT_EQ(errors.size(), 2u);
  for (const auto& e : errors) EXPECT_TRUE(e.has_value());
}

TEST(OpenAi, UnitPieces) {
  EXPECT_EQ(ChatCompletionsUrl("http://h:8000"), "http://h:8000/v1/chat/completions");
  EXPECT_EQ(ChatCompletionsUrl("http://h:8000/v1/"), "http://h:8000/v1/chat/completions");
  EXPECT_EQ(ChatCompletionsUrl("https://x/api/chat/completions"), "https://x/api/chat/completions");
  auto r = ParseChatResponse(FakeOpenAiServer::CompletionJson("hi", 3, 4));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->content, "hi");
  EXPECT_EQ(r->prompt_tokens, 3);
  EXPECT_EQ(r->completion_tokens, 4);
  EXPECT_EQ(r->finish_reason, "stop");
  EXPECT_FALSE(ParseChatResponse(R"({"choices": []})").ok());
  EXPECT_FALSE(ParseChatResponse("<html>").ok());
  EXPECT_EQ(ErrorBodyMessage(FakeOpenAiServer::ErrorJson("bad model", "invalid_request_error")), "bad model");
  const auto s = SummarizeLatencies({0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0});
  EXPECT_DOUBLE_EQ(s.p50_s, 0.5);
  EXPECT_DOUBLE_EQ(s.p90_s, 0.9);
  EXPECT_DOUBLE_EQ(s.max_s, 1.0);
}

// Bounded concurrency: with --concurrency c the server has c requests in hand at once, and never
// more. The first c requests wait at the server until all c have arrived, so they can only pass if
// the client sends them together. (Throughput and client CPU per request are measured by
// bench/navi_bench.cc, not asserted here.)
TEST(OpenAi, ConcurrencyIsReachedAndBounded) {
  for (int c : {1, 4, 16}) {
    std::mutex mu;
    std::condition_variable cv;
    int arrived = 0, in_flight = 0, max_in_flight = 0;
    FakeOpenAiServer server([&](int, const nlohmann::json&) {
      {
        std::unique_lock<std::mutex> lock(mu);
        ++arrived;
        max_in_flight = std::max(max_in_flight, ++in_flight);
        cv.notify_all();
        cv.wait_for(lock, std::chrono::seconds(30), [&] { return arrived >= c; });
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      std::lock_guard<std::mutex> lock(mu);
      --in_flight;
      return FakeReply{};
    });
    RunDir run("conc" + std::to_string(c), 3 * c, server.endpoint(), 64);
    run.o.concurrency = c;
    run.o.no_cache = true;
    NaviGenStats stats;
    ASSERT_TRUE(RunNaviGen(run.o, &stats).ok());
    EXPECT_EQ(server.requests(), 3 * c);
    EXPECT_EQ(stats.rows_with_error, 0);
    EXPECT_EQ(max_in_flight, c) << "concurrency " << c;
  }
}

}  // namespace
}  // namespace navidrive::navi
