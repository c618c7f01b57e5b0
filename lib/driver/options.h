// The Driver's options and summaries: the plain, torch-free types that driver-sft's flags bind to
// and that every layer under lib/driver reads (data/ excepted: it sits below them). The entry
// points that take them are in driver.h.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "driver/data/dataset.h"
#include "driver/data/model_config.h"
#include "util/status.h"

namespace navidrive::driver {

// How --samples M become K candidates (sample/consensus.h): the k-means clusters around the
// median, or risk selection.
enum class Selection { kClusters, kRisk };
Result<Selection> ParseSelection(std::string_view name);  // "clusters" | "risk"

// Data-parallel training's launch (read from the launcher's environment by
// train/collective_launch.h).
inline constexpr int kDefaultMasterPort = 29500;

struct DistributedOptions {
  int rank = 0;
  int world_size = 1;  // 1: a single process, nothing is connected
  int local_rank = 0;  // rank on this node (picks the GPU with --device cuda)
  std::string master_addr;
  int master_port = kDefaultMasterPort;
  int timeout_s = 60;  // a collective or the rendezvous waiting longer fails (a rank died or hangs)
  std::string launcher;  // "torchrun" or "srun": which variables these came from (for messages)
  bool enabled() const { return world_size > 1; }
  Status Check() const;
};

enum class Device { kCpu, kCuda };
const char* DeviceName(Device device);
Result<Device> ParseDevice(std::string_view name);  // "cpu" | "cuda"

// How train runs the LM's forward and backward (model/fast_step.h): kFast writes the linear
// layers and the causal attention over each row's real positions out over oneDNN products;
// kReference is torch's autograd over the same modules (the first implementation, slower; the
// same losses and gradients up to float rounding).
enum class TrainStep { kFast, kReference };
const char* TrainStepName(TrainStep step);
Result<TrainStep> ParseTrainStep(std::string_view name);  // "fast" | "reference"

// The fast step's linear-layer products (--precision): kAuto is bf16 where the CPU multiplies
// bfloat16 natively (AVX-512 BF16) and oneDNN's bfloat16 product is there, fp32 elsewhere; kBf16
// asks for it wherever oneDNN has the product. The weights, gradients and optimizer stay float;
// the reference step is float always.
enum class TrainPrecision { kAuto, kFloat, kBf16 };
const char* TrainPrecisionName(TrainPrecision p);
Result<TrainPrecision> ParseTrainPrecision(std::string_view name);  // "auto" | "fp32" | "bf16"

struct TrainOptions {
  ShardPaths train;
  ShardPaths val;  // val.clips empty: no validation
  PromptOptions prompt;
  ModelConfig model;
  // model.context was given (--context): it is not sized from the data, and an example longer
  // than it is an error. Otherwise, with reasoning in the prompt, the context grows from the
  // preset's to hold the longest example whole (rounded up to 64 tokens).
  bool context_given = false;
  std::string out_dir;
  int epochs = 3;
  int grad_accum = 16;
  int batch_size = 1;  // sequences per micro-batch
  double lr = 1e-3;
  double warmup_frac = 0.05;
  double min_lr_frac = 0.1;
  double weight_decay = 0.01;
  double clip_norm = 1.0;
  uint64_t seed = 0;
  bool resume = false;
  // --out may hold another run: it is removed first (without this, such a directory is refused).
  bool overwrite = false;
  // A trained Driver LM directory to start from (fine-tuning): its model config and tokenizer
  // replace the preset's, its weights the random initialization; optimizer and schedule start
  // fresh. The prompt options may differ (e.g. reasoning added), the image encoder may not.
  std::string init_dir;
  int threads = 0;  // 0: torch's default
  Device device = Device::kCpu;
  TrainStep step = TrainStep::kFast;
  TrainPrecision precision = TrainPrecision::kAuto;
  int64_t max_steps = -1;  // stop after this many optimizer steps (benchmarks); -1: all
  std::string export_jsonl;  // also write the training examples as chat JSONL here
  std::string tokenizer_reasons;  // a reasons shard whose texts join the tokenizer's corpus
  // Reasoning dropout (joint training): each training example's reasoning is left out with this
  // probability, drawn once per example from the seed, so one model learns to drive with the text
  // and without it. Validation keeps every text. 0: off.
  double reason_dropout = 0;
  // model.max_step_m is the decode's step bound, saved in config.json (> 0 here); train warns when
  // more than 1 % of the training clips' own truth takes a longer step.
  // This process's rank among the processes of a data-parallel run (world size 1: alone). Each
  // rank trains on its part of every optimizer step's sequences; rank 0 writes the directory.
  DistributedOptions dist;
  Status Check() const;
};

// The torch threads training runs with: `threads` up to the machine's cores, capped there with a
// warning (a step at --threads 1000 on 2 cores ran over 60 s, 7.4 s at 2).
int TrainThreads(int threads);

struct TrainSummary {
  std::vector<double> step_losses;  // per optimizer step: mean NLL per target token
  std::vector<double> val_losses;   // per epoch (empty without validation)
  int64_t steps = 0;
  int64_t tokens = 0;  // non-pad tokens through forward + backward
  double seconds = 0;
  double tokens_per_s = 0;
  int64_t parameters = 0;
  int64_t truncated_prompts = 0;
  int64_t longest_sequence = 0;     // tokens, prompt and target, over training and validation
  double reasoning_tokens = 0;      // mean tokens per reasoning text in the prompts (0: none)
  int64_t examples = 0;
  std::string precision = "fp32";  // the linear layers' products that ran: fp32 or bf16
  std::vector<double> peak_rss_mb;  // per rank: its peak resident memory over the run (MB)
  int start_epoch = 0;  // first epoch trained by this call (> 0 after --resume)
  double gradient_sum_seconds = 0;  // in the all-reduce of the gradients (world size > 1)
};

// How predict runs the model step over the rows of one prompt (sample/sampler.h): kSharedPrefix
// attends to the prompt's keys / values once for all its rows; kReference repeats them for every
// row: the model's own forward pass, as the first implementation (several times slower).
enum class Decoder { kSharedPrefix, kReference };
const char* DecoderName(Decoder decoder);
Result<Decoder> ParseDecoder(std::string_view name);  // "shared-prefix" | "reference"

struct PredictOptions {
  std::string model_dir;
  // More models whose samples pool with model_dir's (--model given more than once): the same
  // recipe trained with other --seed (the same config.json but for "decode": architecture,
  // tokenizer, prompt). With --samples only: each model decodes its share of a clip's samples
  // (the first ones one more when they do not divide evenly), drawn as those rows of a clip's
  // samples would be by one model, and the candidates are chosen from them all; the step bound
  // is model_dir's (or --max-step-m).
  std::vector<std::string> ensemble;
  ShardPaths shards;  // clips (+ commands / reasons / dataroot as the model's prompt needs)
  std::string out_path;
  // The prompt leaves out the reasoning the model was trained with (a model trained with
  // --reason-dropout drives with the text and without it); saved in the shard's params.
  bool no_reason = false;
  int k = 6;
  bool greedy_first = true;  // candidate 0 is the greedy decode, 1..k-1 sampled (without samples)
  // > 0: decode this many samples per clip (>= k) and write k candidates chosen from them
  // (consensus.h): candidate 0 their coordinate-wise median, 1..k-1 by `select` — risk selection
  // from the cluster means and the samples, or the means of the k-means clusters around the
  // median; greedy_first does not apply.
  int samples = 0;
  Selection select = Selection::kRisk;
  double temperature = 0.7;
  double top_p = 0.8;
  bool constrained = true;  // grammar-constrained decoding
  int batch_size = 0;       // clips per decoding batch (x k or samples rows); 0: ClipsPerBatch()
  int64_t stride = 1;       // predict every stride-th clip
  uint64_t seed = 0;
  // Decoding threads (0: one per core): that many clip batches decode at once, each on one core
  // (lanes.h); the candidates are the same whatever the count.
  int threads = 0;
  Device device = Device::kCpu;
  Decoder decoder = Decoder::kSharedPrefix;
  // The step bound of the grammar-constrained decode (grammar.h StepBound): no waypoint farther
  // than this from the one before. Unset: the model's (config.json "decode"; none in a model
  // trained before the bound, with a warning).
  std::optional<double> max_step_m;
  Status Check() const;
  // --batch-size, or when 0 enough clips for about kAutoBatchRows decoded rows (at least one): on
  // the CPU a batch's keys / values then stay in cache, which is worth more than larger matrix
  // products (at --samples 96, one clip per batch samples 1.7x faster on 2 cores than 8 clips; at
  // --k 6, 8 clips 1.17x faster than 16).
  int ClipsPerBatch() const;
  static constexpr int kAutoBatchRows = 48;
  static constexpr int kAutoBatchRowsGpu = 768;
};

struct PredictSummary {
  int64_t rows = 0;
  int64_t candidates = 0;
  int64_t parse_failures = 0;
  int64_t truncated_prompts = 0;
  int64_t generated_tokens = 0;
  double seconds = 0;
  double trajectories_per_s = 0;
  double tokens_per_s = 0;  // generated tokens
  // The step bound decoded under (0: none), the decoded rows (samples) where a drawn token would
  // have crossed it at least once, and the tokens redrawn for it.
  double max_step_m = 0;
  int64_t decoded_rows = 0;
  int64_t bound_hit_rows = 0;
  int64_t bound_redraws = 0;
};

}  // namespace navidrive::driver
