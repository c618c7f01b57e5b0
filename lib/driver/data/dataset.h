// The Driver's examples, assembled from row-aligned shards (clips + commands [+ reasons]
// [+ actions]): prompt = system prompt + [Navigator reasoning] + ego status + [command] + user
// prompt; target = the 12 future waypoints "(x1, y1), ..., (x12, y12)" with 2 decimals, or the 12
// unicycle actions "(a1, k1), ..." (a: 2 decimals, kappa: 3) in action-target mode.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "clip/clips_layout.h"
#include "util/status.h"

namespace navidrive::driver {

// The numbers a target holds: the 12 future (x, y) waypoints, or the 12 (a, kappa) actions.
inline constexpr int kTargetValues = 2 * clip::kNumFuture;

inline constexpr int kNumFuture = clip::kNumFuture;
inline constexpr int kNumPast = clip::kNumPast;
// Numeric ego inputs of the MLP baseline: wp_past (12), speed, accel (2), yaw rate, command
// one-hot (6).
inline constexpr int kNumEgoFeatures = 12 + 1 + 2 + 1 + 6;
inline constexpr int kCommandFeatureBegin = 16;  // the one-hot's first index

enum class Target { kWaypoints, kActions };
const char* TargetName(Target t);
Result<Target> ParseTarget(std::string_view name);

// Which inputs go into the prompt (the paper's Table 3 switches) and what the model emits.
// Whose reasoning a clip's prompt carries: its own, or (the ablation's control) that of a clip
// of another scene: the rows sorted by scene, each takes the text of the row the largest scene's
// row count further on (cyclically), a permutation in which no text stays in its scene, so the
// prompts hold the same texts and none of their information about the clip.
enum class ReasonFrom { kOwn, kOtherScene };
const char* ReasonFromName(ReasonFrom r);
Result<ReasonFrom> ParseReasonFrom(std::string_view name);  // "own" | "other-scene"

struct PromptOptions {
  bool reason = true;
  ReasonFrom reason_from = ReasonFrom::kOwn;
  bool command = true;
  bool image = false;
  Target target = Target::kWaypoints;
};

struct ShardPaths {
  std::string clips;
  std::string commands;  // required when PromptOptions::command or for the MLP's one-hot
  std::string reasons;   // required when PromptOptions::reason
  std::string actions;   // required for training with Target::kActions
  std::string dataroot;  // images: image_paths are relative to it
};

struct Example {
  std::string token;
  std::string scene_name;
  std::string system;     // system prompt
  std::string reasoning;  // Navigator text ("" when off or absent)
  std::string user;       // ego status + command + user prompt (after the reasoning)
  std::string target;     // assistant text ("" when the target is unknown)
  std::array<double, 3 * kNumFuture> wp_future{};
  std::array<double, kNumEgoFeatures> ego{};
  double speed_mps = 0;
  std::string image_path;  // absolute CAM_FRONT path, "" when images are off
};

// The full user message as the chat export writes it: reasoning block + user.
std::string UserMessage(const Example& e);

// The reasoning texts of `examples` moved to clips of other scenes (ReasonFrom::kOtherScene).
// Fails when one scene holds more than half the rows (no such permutation exists).
Status MoveReasonsToOtherScenes(std::vector<Example>* examples);

// Reasoning dropout: each example's reasoning is emptied with probability p, drawn per example from
// (seed, its row), so the same data and seed drop the same rows. Returns how many were dropped
// (of those that had a text).
int64_t DropReasons(std::vector<Example>* examples, double p, uint64_t seed);

struct AssembleStats {
  int64_t rows = 0;
  int64_t without_reason = 0;   // reason on, but the row's text is null or empty
  int64_t without_actions = 0;  // actions target, but the row has no actions (skipped)
};

// Reads and joins the shards. Errors: missing / empty / undeclared shards, row counts or tokens
// that disagree (naming row and both tokens), a command shard missing while needed, a missing
// CAM_FRONT path with images on. `need_target` = false (prediction) allows absent actions.
Result<std::vector<Example>> AssembleExamples(const ShardPaths& paths, const PromptOptions& options,
                                              bool need_target, AssembleStats* stats = nullptr);

std::string FormatWaypointTarget(const double* wp_future /* 12 x (x, y, yaw) */);
std::string FormatActionTarget(const double* actions /* 12 x (a, k) */);

// Chat-format JSONL: {"id", "messages": [{"role": "system"|"user"|"assistant", "content"}],
// "images": [...]} one line per example.
Status WriteChatJsonl(const std::vector<Example>& examples, const std::string& path);

// The examples a model kind is trained on, assembled with the prompt it reads.
struct TrainingSet {
  PromptOptions prompt;
  std::vector<Example> train;
  std::vector<Example> val;  // empty: no validation
};

}  // namespace navidrive::driver
