// eval-l2's entry point: score prediction shards and the built-in baselines against a clips shard
// and write the report directory:
//   metrics.json   per model entry, the DESIGN.md keys: selection, at_time{l2_1s..l2_6s},
//                  averaged{l2_1s..l2_3s}, ade, fde, failure_rate, n (null where n == 0)
//   report.json    everything else, each number labeled: protocol, bad-input counts, 95 % CIs,
//                  collision rates, per-command / per-scene breakdowns, paired comparisons
//   report.md      the tables in the paper's layout (Method | L2 1s 2s 3s Avg.), both conventions
//   per_clip.arrow the declared `metrics` shard: one row per (model entry, clip)
//   l2_vs_horizon.png, per_command.png, bev_*.png, cam_*.png (when images exist), clip_*.glb,
//   index.html     the figures and every table of report.md on one page
// A prediction shard with K > 1 gives two entries: NAME (min-of-K by ADE, or by FDE with
// --min-by fde) and NAME.single (the first candidate). Baselines are single-trajectory entries.
//
// The stage is a pipeline of parts: load the shards, score them into a report model
// (internal/report_model.h), then one writer per output (internal/report_writers.h).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "clip/plausibility.h"
#include "eval/baselines.h"
#include "eval/metrics.h"
#include "util/status.h"

namespace navidrive::eval {

struct EvalOptions {
  std::string clips_path;
  // A clip whose speed or acceleration pass these is excluded from the baselines (ego_state_implausible).
  clip::PlausibilityBounds plausible;
  std::vector<std::string> predictions_paths;
  std::vector<std::string> names;  // one per predictions path; default: the file's stem
  // Built-in baselines, in report order; empty for none. Both by default, so a report always has
  // a floor.
  std::vector<Baseline> baselines = {Baseline::kConstantVelocity, Baseline::kConstantAccelYawRate};
  std::string commands_path;  // optional: per-command breakdown
  std::string reasons_path;   // optional: text beside the camera overlay
  std::string dataroot;       // optional: where clips' image_paths are (camera overlays)
  std::string out_dir;
  Selection min_by = Selection::kMinAde;  // min-of-K rule: kMinAde (the paper's code) | kMinFde
  int k = 0;                              // first k candidates; 0: all
  bool drop_invalid_candidates = false;
  double failure_threshold_m = 2.0;
  int bootstrap_resamples = 1000;
  uint64_t seed = 0;
  int num_samples = 4;                     // BEV / camera figures
  std::vector<std::string> sample_tokens;  // instead of the automatic choice
  bool figures = true;                     // PNGs, index.html figures and the .glb
  bool summary = false;                    // fill EvalResult::summary (eval-l2 --summary prints it)
  // Also refuses two --predictions of one name, or one named as a baseline.
  Status Check() const;
  std::string PredictionName(size_t p) const;  // --name, or the file's stem
};

struct EntrySummary {
  std::string name;
  std::string selection;  // its label: "min_ade_of_6", "single", ...
  Selection rule = Selection::kSingle;
  bool is_baseline = false;
  Summary summary;
};

struct EvalResult {
  std::vector<EntrySummary> entries;
  int64_t rows_excluded = 0;  // over all prediction shards
  std::string summary;        // with options.summary: the terminal summary
};

Status RunEval(const EvalOptions& options, EvalResult* result = nullptr);

}  // namespace navidrive::eval
