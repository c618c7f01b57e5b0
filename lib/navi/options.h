// navi-gen's options and run statistics, shared by RunNaviGen (navi/generate.h), the Navigator
// backends (navi/navigator.h) and the registry that binds their flags (navi/registry.h).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "navi/grounded.h"
#include "navi/image.h"
#include "navi/openai.h"
#include "util/cli.h"
#include "util/status.h"

namespace navidrive::navi {

// The Navigator backends; the registry (navi/registry.h) holds their names, flags and factories.
enum class Backend { kGrounded, kReplay, kOpenAi, kNone };

struct NaviGenOptions {
  std::string clips_path;
  std::string commands_path;  // optional: else the endpoint rule derives the command
  std::string out_path;
  Backend backend = Backend::kGrounded;
  std::string replay_path;
  // openai
  std::string dataroot;     // image paths of the clips shard are relative to it
  std::string prompts_dir;  // empty: the compiled-in pipelines/prompts
  std::string endpoint = "http://localhost:8000/v1";
  std::string model;
  std::string api_key_env;  // empty: no Authorization header
  std::string cache_dir;    // empty: <dir of out>/navi-cache
  bool no_cache = false;
  SamplingParams sampling;
  int samples = 1;  // replies per clip; the first successful one is `text`, all are in `samples`
  int concurrency = 4;
  RetryPolicy retry;
  ImageEncodeOptions image;
  double progress_interval_s = 5.0;
  // grounded
  GroundedOptions grounded;

  cli::ShardSpec shard;
  bool strict = false;
  // The options every backend reads, then the chosen backend's own (its registry entry's check).
  Status Check() const;
};

struct NaviGenStats {
  int64_t rows = 0;
  int64_t rows_with_text = 0;
  int64_t rows_with_error = 0;
  std::vector<std::string> first_errors;  // "row 3 (token ...): ..." up to 10
  // replay
  int64_t replay_missing = 0;
  int64_t replay_unused = 0;  // records of the file that match no clip of this run
  // openai
  int64_t requests_needed = 0;  // clips x samples
  int64_t cache_hits = 0;
  int64_t http_attempts = 0;
  int64_t retries = 0;
  int64_t http_429 = 0, http_5xx = 0, transport_errors = 0;
  int64_t prompt_tokens = 0, completion_tokens = 0;
  int64_t images_encoded = 0;
  double image_encode_cpu_s = 0;
  double client_cpu_s = 0;  // worker threads' CPU, image encoding excluded
  double elapsed_s = 0;
  LatencySummary latency;
};

}  // namespace navidrive::navi
