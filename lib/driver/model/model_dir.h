// Internal to lib/driver: the files of a model directory (driver.h lists them) — config.json
// written and read, the tokenizer checked against it, and the fingerprint that ties the weights
// to the config.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "driver/data/dataset.h"
#include "driver/options.h"
#include "driver/data/model_config.h"
#include "driver/data/tokenizer.h"
#include "util/status.h"

namespace navidrive::driver {

// config.json of a model directory; the key order and number spelling are part of the format
// (the file's hash is the weights' fingerprint).
std::string ConfigJson(const ModelConfig& model, const PromptOptions& prompt, const std::string& tokenizer_hash);
// `text` is the content of `path` (named in errors).
Status ParseConfigJson(const std::string& path, const std::string& text, ModelConfig* model, PromptOptions* prompt,
                       std::string* tokenizer_hash);

// What a checkpoint stores to tie itself to the config.json it was trained under: the hash of the
// config without its "decode" options, which leave the weights as they are.
std::string Fingerprint(const std::string& config_json);

// A saved model directory's config.json, read once: the parsed options and the text.
struct ModelDir {
  std::string dir;
  ModelConfig model;
  PromptOptions prompt;
  std::string config_json;
  std::string tokenizer_hash;
  std::string WeightsPath() const;  // DIR/model.pt
};
// Refuses a directory whose training has not finished (see MarkIncomplete).
Result<ModelDir> ReadModelDir(const std::string& dir);

// DIR/INCOMPLETE, written when training starts and removed once model.pt is written: a killed or
// failed run leaves config.json and tokenizer.json behind, and the marker says they hold no model.
inline constexpr char kIncompleteMarker[] = "INCOMPLETE";
Status MarkIncomplete(const std::string& dir);
// The marked directory for a run to write into: an existing one gets the marker; a new one
// appears with the marker already in it (built beside it and renamed in), so a run killed at any
// point never leaves an unmarked directory without model.pt.
Status CreateMarkedModelDir(const std::string& dir);
Status MarkComplete(const std::string& dir);
// A directory with model.pt and without the marker: a finished model.
bool IsCompleteModelDir(const std::string& dir);

// What ties a directory's checkpoints to the run that wrote them, beyond config.json's fingerprint
// (which the checkpoints hold): the seed and a hash of the schedule and the training examples.
// Kept in DIR/checkpoints/run.json, beside the checkpoints it describes.
struct RunIdentity {
  uint64_t seed = 0;
  std::string schedule_hash;
};
inline constexpr char kRunIdentityFile[] = "checkpoints/run.json";
Status WriteRunIdentity(const std::string& dir, const RunIdentity& id);
// std::nullopt: the directory has none (written before there was one).
Result<std::optional<RunIdentity>> ReadRunIdentity(const std::string& dir);

// Whether `dir` holds any file a training run writes (config.json, model.pt, checkpoints/, ...).
bool HoldsRun(const std::string& dir);
// Whether it holds weights of one: model.pt or a checkpoint (a run killed or failed before its
// first epoch ended has none).
bool HoldsWeights(const std::string& dir);
// Removes those files, checkpoints included; anything else in `dir` stays.
Status RemoveRun(const std::string& dir);

// The step bound predict decodes under (0: none): --max-step-m, else the model's own; none for
// the ego-MLP (it decodes no text) and with --unconstrained (the bound reads the grammar's
// numbers).
double DecodeMaxStepM(const PredictOptions& o, const ModelDir& saved);

// tokenizer.json of a model directory, checked against config.json's hash of its saved bytes (so
// a tokenizer written by an earlier version still matches).
Result<Tokenizer> LoadTokenizer(const ModelDir& saved);

}  // namespace navidrive::driver
