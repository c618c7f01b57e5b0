// navi-gen --backend openai against FakeOpenAiServer (the protocol test double of tests/navi) that
// answers after a fixed latency: requests/s against the ideal concurrency / latency, client CPU per
// request (image encoding excluded) and latency percentiles; and image encoding throughput on
// nuScenes-sized camera JPEGs (decode, resize, re-encode, base64).
//
//   build/bin/navi_bench --benchmark_counters_tabular=true  # concurrency 1, 4, 8, 16, 32; 25 rounds each
//   build/bin/navi_bench --benchmark_filter=Throughput/32
//
// Each throughput case sends rounds x concurrency requests, so the start (every worker encodes
// its first clip and connects at once: ramp_ms, from the first request at the server to the
// last of the first `concurrency`) and the last replies weigh 1/rounds of the run; 32 x 5 and
// 32 x 50 show how much (0.85x and 0.96x of ideal on a loaded 2-core box, 25 rounds 0.94x). Images of the throughput cases are
// small (64 px) so that the client's own work is measured, not OpenCV's; BM_EncodeImage measures
// that separately.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/clips_shard.h"
#include "fake_openai_server.h"
#include "navi/clip_input.h"
#include "navi/generate.h"
#include "navi/image.h"
#include "util/logging.h"

namespace navidrive::navi {
namespace {

constexpr double kLatencyS = 0.2;

std::string BenchDir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("navi_bench_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

// A camera-like picture: a sky-to-road gradient, a horizon, some boxes and sensor noise, so that
// JPEG has texture to code (flat colours would flatter the encoder).
cv::Mat CameraLikeImage(int width, int height, int seed) {
  cv::Mat img(height, width, CV_8UC3);
  for (int y = 0; y < height; ++y) {
    const double t = static_cast<double>(y) / height;
    img.row(y).setTo(t < 0.5 ? cv::Scalar(200 - 80 * t, 160 - 40 * t, 120) : cv::Scalar(90, 90, 95 - 20 * t));
  }
  cv::RNG rng(static_cast<uint64_t>(seed) + 1);
  for (int k = 0; k < 12; ++k) {
    const int x = rng.uniform(0, width - width / 8), y = rng.uniform(height / 3, height - height / 6);
    cv::rectangle(img, cv::Rect(x, y, width / 10, height / 8),
                  cv::Scalar(rng.uniform(0, 255), rng.uniform(0, 255), rng.uniform(0, 255)), cv::FILLED);
  }
  cv::Mat noise(height, width, CV_8UC3);
  rng.fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(6));
  img += noise;
  return img;
}

// n clips with 6 camera JPEGs each under DIR/dataroot; returns the clips shard path.
std::string WriteRun(const std::string& dir, int n, int image_width) {
  std::vector<test_common::ClipsShardRow> rows(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    test_common::ClipsShardRow& r = rows[static_cast<size_t>(i)];
    r.token = "tok" + std::to_string(i);
    r.speed_mps = 2.0 + 0.01 * i;
    for (int k = 0; k < 12; ++k) r.wp_future[3 * k] = r.speed_mps * 0.5 * (k + 1);
    for (int c = 0; c < kNumCameras; ++c) {
      r.image_paths[c] = "samples/" + std::string(kClipCameraOrder[c]) + "/" + r.token + ".jpg";
      const std::filesystem::path p = std::filesystem::path(dir) / "dataroot" / r.image_paths[c];
      std::filesystem::create_directories(p.parent_path());
      cv::imwrite(p.string(), CameraLikeImage(image_width, image_width * 9 / 16, 6 * i + c));
    }
  }
  test_common::ClipsShardColumns columns;
  columns.image_paths = true;
  columns.agents = false;
  columns.producer = "navi-bench";
  const std::string path = dir + "/clips.arrow";
  const Status st = test_common::WriteClipsShard(path, rows, columns);
  if (!st.ok()) {
    std::fprintf(stderr, "%s\n", st.ToString().c_str());
    std::abort();
  }
  return path;
}

void BM_OpenAiThroughput(benchmark::State& state) {
  const int concurrency = static_cast<int>(state.range(0));
  const int rounds = static_cast<int>(state.range(1));
  const int n = concurrency * rounds;
  const std::string dir = BenchDir("tput" + std::to_string(concurrency));
  NaviGenOptions o;
  o.clips_path = WriteRun(dir, n, 64);
  o.out_path = dir + "/reasons.arrow";
  o.backend = Backend::kOpenAi;
  o.dataroot = dir + "/dataroot";
  o.model = "fake-vlm";
  o.no_cache = true;
  o.concurrency = concurrency;
  o.image.max_side = 64;
  o.progress_interval_s = 1e9;
  // Arrival times at the server, for the ramp-up: how long until all `concurrency` are in flight.
  std::vector<std::chrono::steady_clock::time_point> arrivals(static_cast<size_t>(n));
  testing::FakeOpenAiServer server(
      [&](int index, const nlohmann::json&) {
        if (index < n) arrivals[static_cast<size_t>(index)] = std::chrono::steady_clock::now();
        testing::FakeReply r;
        r.delay_s = kLatencyS;
        return r;
      },
      std::max(64, 2 * concurrency));
  o.endpoint = server.endpoint();
  NaviGenStats stats;
  std::chrono::steady_clock::time_point start;
  for (auto _ : state) {
    start = std::chrono::steady_clock::now();
    const Status st = RunNaviGen(o, &stats);
    if (!st.ok() || stats.rows_with_error > 0) {
      state.SkipWithError((st.ok() ? stats.first_errors.front() : st.ToString()).c_str());
      break;
    }
    state.SetIterationTime(stats.elapsed_s);
  }
  const double rps = n / stats.elapsed_s, ideal = concurrency / kLatencyS;
  state.counters["requests"] = n;
  state.counters["req_per_s"] = rps;
  state.counters["ideal_req_per_s"] = ideal;
  state.counters["x_ideal"] = rps / ideal;
  state.counters["client_cpu_ms_per_req"] = 1e3 * stats.client_cpu_s / std::max<int64_t>(1, stats.http_attempts);
  state.counters["encode_ms_per_image"] = 1e3 * stats.image_encode_cpu_s / std::max<int64_t>(1, stats.images_encoded);
  state.counters["latency_p50_ms"] = 1e3 * stats.latency.p50_s;
  state.counters["latency_p99_ms"] = 1e3 * stats.latency.p99_s;
  // From RunNaviGen's start to the first request at the server, and from it to the last of the
  // first `concurrency` (all workers busy).
  const auto ms = [](auto d) { return std::chrono::duration<double, std::milli>(d).count(); };
  state.counters["first_request_ms"] = ms(arrivals[0] - start);
  state.counters["ramp_ms"] = ms(*std::max_element(arrivals.begin(), arrivals.begin() + concurrency) - arrivals[0]);
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_OpenAiThroughput)
    ->ArgNames({"concurrency", "rounds"})
    ->ArgsProduct({{1, 4, 8, 16, 32}, {25}})
    ->Args({32, 5})
    ->Args({32, 50})
    ->Iterations(1)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

// One camera JPEG of width x 9/16 width -> decoded, resized to --image-max-side, re-encoded,
// base64 data URI: what the client does 6 times per clip.
void BM_EncodeImage(benchmark::State& state) {
  const int width = static_cast<int>(state.range(0));
  ImageEncodeOptions options;
  options.max_side = static_cast<int>(state.range(1));
  const std::string dir = BenchDir("encode");
  const std::string path = dir + "/cam.jpg";
  cv::imwrite(path, CameraLikeImage(width, width * 9 / 16, 7));
  int64_t bytes_out = 0;
  for (auto _ : state) {
    auto img = EncodeImageFile(path, options);
    if (!img.ok()) {
      state.SkipWithError(img.status().ToString().c_str());
      break;
    }
    const std::string uri = JpegDataUri(img->jpeg);
    bytes_out += static_cast<int64_t>(uri.size());
    benchmark::DoNotOptimize(uri.data());
  }
  state.counters["images_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["uri_kb"] = state.iterations() ? bytes_out / 1024.0 / state.iterations() : 0;
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_EncodeImage)
    ->ArgNames({"width", "max_side"})
    ->Args({1600, 768})
    ->Args({1600, 448})
    ->Args({1600, 1600})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace navidrive::navi

int main(int argc, char** argv) {
  navidrive::log::SetLevel(navidrive::log::Level::kWarning);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
