#include "driver/data/model_config.h"

#include <cmath>

namespace navidrive::driver {

const char* ModelKindName(ModelKind kind) { return kind == ModelKind::kMlp ? "mlp" : "lm"; }

Result<ModelKind> ParseModelKind(std::string_view name) {
  if (name == "lm") return ModelKind::kLm;
  if (name == "mlp") return ModelKind::kMlp;
  return Status::InvalidArgument("model kind '{}': expected lm or mlp", name);
}

const char* PresetName(Preset preset) { return preset == Preset::kTiny ? "tiny" : "small"; }

Result<Preset> ParsePreset(std::string_view name) {
  if (name == "tiny") return Preset::kTiny;
  if (name == "small") return Preset::kSmall;
  return Status::InvalidArgument("--preset '{}': expected tiny or small", name);
}

Status ModelConfig::Check() const {
  if (d_model < 8 || n_layers < 1 || n_heads < 1 || d_model % n_heads != 0) {
    return Status::InvalidArgument("d_model must be >= 8 and divisible by n_heads; n_layers >= 1");
  }
  if (context < 64) return Status::InvalidArgument("--context must be >= 64");
  const int min_vocab = 260 + (numbers == NumberTokens::kPieces ? Tokenizer::kNumberPieces : 0);
  if (vocab_size < min_vocab) {
    return Status::InvalidArgument("--vocab-size must be >= {} with --number-tokens {}", min_vocab,
                                   NumberTokensName(numbers));
  }
  if (image && (image_h < 16 || image_w < 16)) {
    return Status::InvalidArgument("image encoder needs images of at least 16 x 16");
  }
  if (ego_tokens < 0 || ego_tokens > 16) return Status::InvalidArgument("--ego-tokens must be in [0, 16]");
  if (!(max_step_m >= 0) || !std::isfinite(max_step_m)) {
    return Status::InvalidArgument("max_step_m must be a finite number of meters > 0 (0: no bound), not {}", max_step_m);
  }
  return Status::Ok();
}

ModelConfig PresetConfig(Preset preset) {
  ModelConfig c;
  c.preset = preset;
  if (preset == Preset::kTiny) {
    c.vocab_size = 512, c.d_model = 64, c.n_layers = 2, c.n_heads = 2, c.d_ff = 256, c.context = 512;
  } else {
    c.vocab_size = 2048, c.d_model = 256, c.n_layers = 6, c.n_heads = 8, c.d_ff = 1024, c.context = 1024;
  }
  c.ego_tokens = 4;
  return c;
}

}  // namespace navidrive::driver
