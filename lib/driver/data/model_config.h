// The Driver model's configuration: which kind (the transformer LM or the ego-MLP baseline), the
// tokenizer's size and number spelling, the transformer's shape, and the image / ego encoders.
// Saved in a model directory's config.json (model/model_dir.h) and read back from it.
#pragma once

#include <string_view>

#include "driver/data/tokenizer.h"
#include "util/status.h"

namespace navidrive::driver {

// The LM reads the prompt text (plus the prefix slots); the MLP reads only the numeric ego
// features. config.json spells them "lm" and "mlp".
enum class ModelKind { kLm, kMlp };
const char* ModelKindName(ModelKind kind);
Result<ModelKind> ParseModelKind(std::string_view name);

enum class Preset { kTiny, kSmall };
const char* PresetName(Preset preset);
Result<Preset> ParsePreset(std::string_view name);

// The image encoder pools its last feature map to a 2 x 4 grid, one embedding per cell: the
// number of visual slots follows from the network, so it is a constant, not an option.
// config.json keeps the key "visual_tokens" (always this value) so that its bytes, and the
// readers of earlier versions, stay as they were.
inline constexpr int kVisualGridH = 2;
inline constexpr int kVisualGridW = 4;
inline constexpr int kVisualTokens = kVisualGridH * kVisualGridW;

// The decode's default step bound (driver-sft train --max-step-m): what a car covers in one 0.5 s
// step at 180 km/h.
inline constexpr double kDefaultMaxStepM = 25.0;

struct ModelConfig {
  ModelKind kind = ModelKind::kLm;
  Preset preset = Preset::kSmall;
  int vocab_size = 2048;  // tokenizer target size (the trained one may be smaller)
  NumberTokens numbers = NumberTokens::kPieces;  // how the tokenizer spells numbers (tokenizer.h)
  int d_model = 256;
  int n_layers = 6;
  int n_heads = 8;
  int d_ff = 1024;
  int context = 1024;
  // Front-camera encoder: a 4-layer CNN over the resized CAM_FRONT image, pooled to
  // kVisualTokens embeddings placed before the text.
  bool image = false;
  int image_h = 64;
  int image_w = 128;
  // Ego-status encoder: the numeric ego inputs (past trajectory, speed, accel, yaw rate and, with
  // --command, the command one-hot), normalized and mapped by a 2-layer MLP to ego_tokens
  // embeddings placed after the visual tokens, alongside the same values written as text in the
  // prompt. 0 disables it (the text-only Driver of the paper).
  int ego_tokens = 0;
  int mlp_hidden = 256;
  int mlp_layers = 3;
  // The LM's decode: no waypoint more than this far from the one before (grammar.h StepBound).
  // config.json keeps it apart from the model ("decode": {"max_step_m": B}, left out of the
  // weights' fingerprint); 0: no bound, as in configs written before it.
  double max_step_m = kDefaultMaxStepM;
  Status Check() const;
};

// tiny: 2 layers x 64 wide (CI fixture); small: 6 x 256 (~5 M parameters); both with 4 ego tokens.
ModelConfig PresetConfig(Preset preset);

}  // namespace navidrive::driver
